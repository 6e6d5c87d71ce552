"""PySPH's Sod shock tube as an external solver of sphmood (docs/external.md).

usage: python sod_bench.py SCHEME SCENE_JSON INITIAL_CSV OUT_DIR

Runs PySPH's own example `pysph.examples.gas_dynamics.sod_shocktube` (its
640 | 80 equal-mass layout on [-0.5, 0] | [0, 0.5], its default settings)
with the PySPH scheme SCHEME (e.g. `gsph`, `magma2`) to the scene's
`time.t_end`, on one thread (no `--openmp`). It does not read the particles of
INITIAL_CSV: it checks that their positions and initial states (rho, u, p)
are PySPH's (to 1e-9, relative for the states), so that the errors the
harness measures belong to the problem both codes ran, and stops with exit
status 3 if not. Only the solver's run loop is timed (set-up and
the compilation of PySPH's generated code are excluded): wall seconds
(perf_counter) and CPU seconds (process_time).

Writes OUT_DIR/particles.csv (x,V,rho,u,p of the fluid particles, V = m/rho,
in the order of INITIAL_CSV's fluid rows) and OUT_DIR/summary.json (`steps`,
`t_final`, `wall_s`: the run loop's wall time, and, beside the contract's
fields, `run_cpu_s`, `pysph`, `scheme`). `study bench` (case `pysph`) runs it.
"""
import json
import os
import sys
import time


def fail(code, why):
    sys.stderr.write("sod_bench.py: %s\n" % why)
    return code


def main():
    if len(sys.argv) != 5:
        sys.stderr.write(__doc__)
        return 2
    scheme, scene_path, initial_path, out = sys.argv[1:5]
    with open(scene_path) as f:
        scene = json.load(f)
    if scene.get("dimension") != 1 or abs(scene.get("gamma", 0) - 1.4) > 1e-12:
        return fail(3, "needs a 1D scene with gamma = 1.4 (PySPH's Sod example)")
    tf = float(scene["time"]["t_end"])
    rows0 = []
    with open(initial_path) as f:
        head = f.readline().strip().split(",")
        col = {name: head.index(name) for name in ("kind", "x", "rho", "u", "p")}
        for line in f:
            cells = line.strip().split(",")
            if cells[col["kind"]] == "fluid":
                rows0.append(tuple(float(cells[col[k]]) for k in ("x", "rho", "u", "p")))
    if not rows0:
        return fail(3, "the scene has no fluid particles")
    xs = [r[0] for r in rows0]

    import pysph
    from pysph.examples.gas_dynamics.sod_shocktube import SodShockTube

    work = os.path.join(out, "pysph")
    app = SodShockTube(fname="sod_bench", output_dir=work)
    app.setup(["--scheme", scheme, "--tf", repr(tf), "--disable-output", "-q", "-d", work])
    fluid = [pa for pa in app.particles if pa.name == "fluid"][0]
    theirs = sorted(zip(*fluid.get("x", "rho", "u", "p", only_real_particles=True)))
    ours = sorted(rows0)
    if len(theirs) != len(ours) or any(
            abs(a[0] - b[0]) > 1e-9
            or any(abs(a[k] - b[k]) > 1e-9 * max(1.0, abs(b[k])) for k in (1, 2, 3))
            for a, b in zip(theirs, ours)):
        return fail(3, "the scene's %d fluid particles and their states are not "
                    "PySPH's %d-particle Sod problem" % (len(ours), len(theirs)))
    wall0, cpu0 = time.perf_counter(), time.process_time()
    app.solver.solve(False)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0

    fluid = [pa for pa in app.particles if pa.name == "fluid"][0]
    x, rho, u, p, m = fluid.get("x", "rho", "u", "p", "m", only_real_particles=True)
    # 1D particles keep their order: the k-th from the left is initial's k-th.
    by_x = sorted(range(len(x)), key=lambda k: x[k])
    rank = sorted(range(len(xs)), key=lambda k: xs[k])
    rows = [None] * len(xs)
    for k, j in zip(rank, by_x):
        rows[k] = (x[j], m[j] / rho[j], rho[j], u[j], p[j])
    with open(os.path.join(out, "particles.csv"), "w") as f:
        f.write("x,V,rho,u,p\n")
        for r in rows:
            f.write(",".join("%.17g" % v for v in r) + "\n")
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump({
            "steps": int(app.solver.count),
            "t_final": float(app.solver.t),
            "wall_s": wall,
            "run_cpu_s": cpu,
            "pysph": pysph.__version__,
            "scheme": scheme,
        }, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
