//! Prints the volume spread of the blast-wave disk particles (min, median, max of
//! V / mean V) for both generator sets: `cargo run --release --example disk_volumes`.

fn main() {
    for (name, set) in [
        ("polar", sphmood::scene::disk::GeneratorSet::Polar),
        (
            "random",
            sphmood::scene::disk::GeneratorSet::Random { seed: 2016 },
        ),
    ] {
        let t = std::time::Instant::now();
        let p = sphmood::scene::disk::blast_disk_particles(&set, 74_651, 1.5).expect("disk");
        let mean = p.volumes.iter().sum::<f64>() / p.volumes.len() as f64;
        let mut v: Vec<f64> = p.volumes.iter().map(|x| x / mean).collect();
        v.sort_by(f64::total_cmp);
        println!(
            "{name}: {} particles, V/mean min {:.3} median {:.3} max {:.3} ({:.2} s)",
            v.len(),
            v[0],
            v[v.len() / 2],
            v[v.len() - 1],
            t.elapsed().as_secs_f64()
        );
    }
}
