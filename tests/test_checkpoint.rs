//! Checkpoint and continue (issue 16): a run stopped after `k` steps and
//! continued from its checkpoint ends with bitwise the particles and the
//! summary counts of the uninterrupted run — SPH-ALE with MOOD at degree 3 on
//! the 1D Sod tube (Lagrangian), the steady 2D Ringleb flow (Eulerian: the
//! geometry cache and its lazily fitted MLS operators are restored), and
//! AV-SPH. Only the wall times (`wall_s`, `phases`) may differ.

use sphmood::harness::run::{CheckpointFile, RunOptions};
use sphmood::harness::{CaseOutput, DynParticles, named_scene, run_case};
use std::path::PathBuf;
use std::time::Duration;

fn checkpoint(name: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("checkpoint-{name}-{}.bin", std::process::id()));
    let _ = std::fs::remove_file(&p);
    p
}

fn opts(path: &std::path::Path, every: Option<Duration>, stop_after: Option<u64>) -> RunOptions {
    RunOptions {
        checkpoint: Some(CheckpointFile {
            every,
            stop_after,
            ..CheckpointFile::new(path.to_path_buf(), "test-key".into())
        }),
        ..Default::default()
    }
}

/// Positions, volumes and totals of every particle, as bits.
fn bits(p: &DynParticles) -> Vec<u64> {
    fn of<const D: usize>(p: &sphmood::solver::particles::Particles<D>) -> Vec<u64> {
        let mut v = Vec::new();
        for i in 0..p.len() {
            v.extend(p.pos[i].iter().map(|x| x.to_bits()));
            v.push(p.vol[i].to_bits());
            v.push(p.q[i].rho.to_bits());
            v.extend(p.q[i].mom.iter().map(|x| x.to_bits()));
            v.push(p.q[i].energy.to_bits());
        }
        v
    }
    match p {
        DynParticles::One(p) => of(p),
        DynParticles::Two(p) => of(p),
    }
}

/// The summary without its wall times.
fn counts(c: &CaseOutput) -> serde_json::Value {
    let mut v = serde_json::to_value(&c.summary).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("wall_s");
    o.remove("phases");
    v
}

fn same(a: &CaseOutput, b: &CaseOutput, what: &str) {
    assert_eq!(counts(a), counts(b), "{what}: summaries differ");
    assert!(
        bits(&a.particles) == bits(&b.particles),
        "{what}: particles differ"
    );
    assert_eq!(
        serde_json::to_value(&a.errors).unwrap(),
        serde_json::to_value(&b.errors).unwrap(),
        "{what}: errors differ"
    );
}

/// Runs `scene` through, then stopped after each of `stops` steps and
/// continued, and checks the pieces end where the whole run ends.
fn continue_is_bitwise(name: &str, sets: &[&str], stops: &[u64]) -> CaseOutput {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let scene = named_scene(name, &sets).unwrap();
    let whole = run_case(&scene, &RunOptions::default()).unwrap();
    assert!(
        whole.summary.failure.is_none(),
        "{:?}",
        whole.summary.failure
    );
    let path = checkpoint(name);
    for &k in stops {
        assert!(k < whole.summary.steps, "stop {k} past the end");
        let e = run_case(&scene, &opts(&path, None, Some(k))).unwrap_err();
        assert!(e.contains(&format!("stopped after step {k}")), "{e}");
        assert!(path.exists());
    }
    let pieces = run_case(&scene, &opts(&path, None, None)).unwrap();
    same(&whole, &pieces, &format!("{name} stopped at {stops:?}"));
    let _ = std::fs::remove_file(&path);
    whole
}

#[test]
fn sod_mood_degree_3_continues_bitwise() {
    let whole = continue_is_bitwise(
        "sod-t1",
        &["particles.n=100", "scheme.degree=3", "scheme.mood=true"],
        &[7, 30],
    );
    // MOOD did work in the run (the continued pieces must carry its counts).
    let m = &whole.summary.mood;
    assert!(m.stages > 0 && m.dmp + m.pad > 0, "{m:?}");
    assert!(m.degree_counts[0] > 0 && m.degree_counts[3] > 0, "{m:?}");
}

#[test]
fn robust_lagrangian_vortex_with_shift_continues_bitwise() {
    // Moving particles in 2D under robust: the smooth stencil, the region
    // detector's moving frame and the shift's transport record all carry
    // across a checkpoint.
    let whole = continue_is_bitwise(
        "vortex-lagrangian",
        &[
            "particles.n=16",
            "scheme.degree=2",
            "scheme.preset=\"robust\"",
            "scheme.shift=1",
        ],
        &[1, 3],
    );
    let t = whole.summary.transport.expect("a transport record");
    assert!(t.particle_stages > 0 && t.mean_relative > 0.0, "{t:?}");
}

#[test]
fn ringleb_steady_continues_bitwise() {
    // Eulerian: the continued run rebuilds the geometry cache with the
    // operators the stopped one had fitted, without counting them again.
    let whole = continue_is_bitwise(
        "ringleb",
        &["particles.n=12", "scheme.degree=3", "time.max_steps=400"],
        &[1, 25],
    );
    let s = whole.summary.steady.unwrap();
    assert!(s.initial_residual > 0.0 && s.residual < s.initial_residual);
}

#[test]
fn eulerian_sod_with_lowered_degrees_continues_bitwise() {
    // Fixed particles and a shock: MOOD lowers degrees, so the geometry cache
    // holds operators of degrees 1 and 2 fitted lazily, from the positions of
    // their stage; the checkpoint carries them.
    let whole = continue_is_bitwise(
        "sod-t1",
        &["particles.n=100", "scheme.degree=3", "motion=eulerian"],
        &[3, 40],
    );
    let d = whole.summary.mood.degree_counts;
    assert!(d[1] > 0 && d[2] > 0, "{d:?}");
}

#[test]
fn av_sph_continues_bitwise() {
    continue_is_bitwise("sod-t1", &["particles.n=100", "scheme.name=av-sph"], &[13]);
}

#[test]
fn checkpoints_at_every_step_change_nothing() {
    // A zero interval writes a checkpoint after every step; the run's result
    // is that of a run without checkpoints, and the checkpoint is the last step's.
    let sets: Vec<String> = ["particles.n=60", "scheme.degree=2"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let scene = named_scene("sod-t1", &sets).unwrap();
    let plain = run_case(&scene, &RunOptions::default()).unwrap();
    let path = checkpoint("every-step");
    let with = run_case(&scene, &opts(&path, Some(Duration::ZERO), None)).unwrap();
    same(&plain, &with, "checkpoints every step");
    // The last checkpoint holds the state of the step before the last.
    let rec =
        sphmood::solver::checkpoint::Record::from_bytes(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(rec.u64("loop.step").unwrap(), plain.summary.steps - 1);
    assert_eq!(rec.text("key").unwrap(), "test-key");
    // A checkpoint under another key is not continued: the run starts over
    // (and gives the same result).
    let other = CheckpointFile::new(path.clone(), "other-key".into());
    assert!(other.load().unwrap().is_none());
    let required = CheckpointFile {
        require: true,
        ..other
    };
    assert!(required.load().unwrap_err().contains("not usable"));
    let _ = std::fs::remove_file(&path);
}
