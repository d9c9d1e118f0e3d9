"""railvib benchmark: solver cost per step and per DOF-step, scaling, peak memory, CLI time.

    python benchmarks/bench.py [--quick] [--out benchmarks/results/bench.json]

Every figure is the best of ``--repeat`` runs on one thread (the core is single-threaded).
Peak memory is the peak resident set of a fresh process that runs one case with its
default outputs. Scaling runs start with the whole train on the deformable track so that every
step carries the full contact coupling, and run a fixed number of steps.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import railvib

HERE = Path(__file__).resolve().parent


def best_solver_time(case, repeat):
    best = None
    for _ in range(repeat):
        res = railvib.simulate(case)
        best = res.solver_seconds if best is None else min(best, res.solver_seconds)
    return best, res


def row(label, case, repeat):
    t, res = best_solver_time(case, repeat)
    n_w = res.contact_force.shape[1]
    return {
        "case": label,
        "law": case.contact.law,
        "n_dof": res.n_dof,
        "n_wheelsets": n_w,
        "n_steps": res.n_steps,
        "solver_s": t,
        "us_per_step": 1e6 * t / res.n_steps,
        "us_per_dof_step": 1e6 * t / res.n_steps / res.n_dof,
        "newton_iterations_per_step": res.newton_iterations / res.n_steps,
    }


def integrator_rows(base, repeat):
    """Each scheme of the registry on the reference case; the explicit Zhai scheme at 0.9 of
    the stability limit the core computes for the case (it refuses the reference step)."""
    rows = []
    for name in railvib.SCHEMES:
        case = base.with_overrides({"solver.scheme": name})
        if name == "zhai":
            try:
                railvib.simulate(case.with_overrides({"solver.end_time": 1e-3}))
            except railvib.CaseError as exc:
                limit = float(str(exc).split("about ")[1].split(" s")[0])
                case = case.with_overrides({"solver.time_step": 0.9 * limit, "output.every": max(1, round(1e-4 / (0.9 * limit)))})
        try:
            r = row(f"integrator: {name}", case, repeat)
        except railvib.DivergenceError:
            print(f"integrator {name}: diverges at the reference time step (conditionally stable); left out")
            continue
        r["group"] = "integrator"
        rows.append(r)
    return rows


def _kernel_exe(d):
    exe = Path(d) / "kernel"
    subprocess.run(["cc", "-O3", "-march=native", "-o", str(exe), str(HERE / "kernel.c"), "-lm"], check=True, capture_output=True)
    return exe


def c_kernel_seconds(n_dof, n_steps, n_wheels, support):
    """Build and run benchmarks/kernel.c (the minimum per-step work in plain C, -O3
    -march=native) with railvib's own column support."""
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run([str(_kernel_exe(d)), str(n_dof), str(n_steps), str(n_wheels), str(support)], check=True, capture_output=True, text=True)
        return float(out.stdout.split()[0])


def read_bandwidth(nbytes):
    """Bytes per second of reading a buffer of ``nbytes`` again and again (kernel.c --bandwidth)."""
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run([str(_kernel_exe(d)), "--bandwidth", str(int(nbytes))], check=True, capture_output=True, text=True)
        return float(out.stdout.split()[0])


def step_traffic(n, wheels, support, half_band=3):
    """Bytes moved and flops of the minimum per-step work (kernel.c): the mass and damping bands
    and the Cholesky factor (read twice), about 15 passes over the state vectors, and per wheel
    one column over its support; flops of the two mat-vecs, the two substitutions, the Newmark
    updates and the column updates."""
    w = half_band + 1
    nbytes = 8 * (4 * n * w + 15 * n + wheels * 3 * support)
    flops = n * (4 + 8 * half_band) + n * 2 * (2 * half_band + 1) + 15 * n + wheels * (2 * support + 8)
    return nbytes, flops


def cli_overhead(base, repeat):
    """Seconds of ``railvib --help`` and of a whole ``railvib run`` of the reference case (a
    fresh process: start-up, imports, the run, the NetCDF file), best of ``repeat``."""
    out = {}
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([sys.executable, "-m", "railvib", "example", "stiffness-step", "--out", "c.toml"], cwd=d, check=True, capture_output=True)
        for label, args in (("help", ["--help"]), ("run", ["run", "c.toml", "--out", "r.nc"])):
            best = None
            for _ in range(repeat):
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "railvib", *args], cwd=d, check=True, capture_output=True)
                t = time.perf_counter() - t0
                best = t if best is None else min(best, t)
            out[label] = best
        out["file_mb"] = (Path(d) / "r.nc").stat().st_size / 1e6
    return out


def whole_simulate_seconds(case, repeat):
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        railvib.simulate(case)
        t = time.perf_counter() - t0
        best = t if best is None else min(best, t)
    return best


def assembly_seconds(length_km, repeat):
    """Assembly of a Winkler track of the reference's properties, 0.5 m elements."""
    from railvib.model.beam import assemble_track

    base = railvib.example_case().track
    length = 1000.0 * length_km
    track = dataclasses.replace(base, length=length, foundation=(dataclasses.replace(base.foundation[0], start=0.0, end=length),))
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        assemble_track(track)
        t = time.perf_counter() - t0
        best = t if best is None else min(best, t)
    return best


def peak_memory_mb(law):
    """Peak resident set (VmHWM) of a fresh process that runs the reference case. (Not
    ``ru_maxrss``: Linux keeps that across exec, so a child started from a big benchmark
    process would report the parent's size.)"""
    code = (
        "import railvib\n"
        f"r = railvib.simulate(railvib.example_case().with_contact_law({law!r}))\n"
        "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0]\n"
        "print(int(hwm.split()[1]) / 1024)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def full_train_case(base, *, length, vehicles, element_length, dt, steps):
    veh = base.train.vehicles[0]
    import dataclasses

    train = dataclasses.replace(base.train, vehicles=(dataclasses.replace(veh, count=vehicles),))
    extent = (vehicles - 1) * veh.pitch + veh.extent
    if extent + 2 > length:
        raise ValueError(f"train of {vehicles} vehicles does not fit on {length} m")
    train = dataclasses.replace(train, start_position=extent + 1.0)
    track = base.track.with_foundation(*[dataclasses.replace(s, start=s.start * length / base.track.length, end=s.end * length / base.track.length) for s in base.track.foundation])
    track = dataclasses.replace(track, length=length, element_length=element_length)
    case = dataclasses.replace(base, track=track, train=train)
    return case.with_overrides({"solver.time_step": dt, "solver.end_time": steps * dt, "output.sections": [length / 2], "output.field_every": 0})


def track_model_rows(repeat):
    """The reference train (3 vehicles, 60 m/s, linear-hertz) on 100.2 m of track, the same
    0.15 m rail elements throughout: the Winkler beam against the discrete track (0.6 m
    spacing, 4 elements per spacing) in its variants."""
    tz = railvib.example_case("transition-zone").with_overrides({"contact.law": "linear-hertz", "contact.one_sided": False, "output.field_every": 0, "output.supports": []})
    data = railvib.config.to_dict(tz)
    track = data["track"]
    track.pop("supports")
    track.update(model="winkler", element_length=0.15, foundation=[{"start": 0.0, "end": 100.2, "stiffness": 8.3e7, "damping": 1.0e5}])
    winkler = railvib.case.case_from_dict(data)
    uniform = tz.with_overrides({"track.supports.segments": [], "track.supports.voids": []})
    variants = [
        ("Winkler, 0.15 m elements", winkler),
        ("discrete, no ballast mass", uniform.with_overrides({"track.supports.ballast_mass": 0.0, "track.supports.subgrade_stiffness": 0.0, "track.supports.subgrade_damping": 0.0})),
        ("discrete, ballast mass", uniform),
        ("discrete, ballast shear", uniform.with_overrides({"track.supports.ballast_shear_stiffness": 1.568e8, "track.supports.ballast_shear_damping": 1.6e5})),
        ("discrete, Timoshenko rail", uniform.with_overrides({"track.rail.theory": "timoshenko", "track.rail.area": 7.67e-3})),
        ("transition-zone example", tz),
    ]
    out = []
    for label, case in variants:
        r = row(f"track model: {label}", case, repeat)
        r["group"] = "track model"
        out.append(r)
    return out


def window_rows(repeat, steps):
    """The 16-car train (64 wheelsets) of the long-train example at 80 m/s over FRA class 4 track
    on a co-moving window (+-30 m), the line 1, 10 and 100 km long, and the whole line modelled
    (1 and 10 km) side by side: the cost of a step is the difference of runs of 5N and N steps
    over 4N (what a run's length adds; a long difference, steady against this machine's noise),
    the fixed cost (line definition, irregularity synthesis, first assembly, outputs over the
    line) is the rest."""
    import dataclasses

    base = railvib.example_case("long-train")
    extent = float(base.train.layout().offsets.max())
    out = []
    for km, window in ((1, True), (10, True), (100, True), (1, False), (10, False)):
        length = 1000.0 * km
        track = dataclasses.replace(base.track, length=length, foundation=(railvib.FoundationSegment(start=0.0, end=length, stiffness=1.3e8, damping=2.8667e5),), window=railvib.Window() if window else None)
        case = dataclasses.replace(base, track=track, train=dataclasses.replace(base.train, start_position=extent + 1.0))
        times = {}
        for n in (steps, 5 * steps):
            c = case.with_overrides({"solver.end_time": n * case.solver.time_step, "output.sections": [extent + 100.0]})
            times[n], res = best_solver_time(c, repeat)
        per_step = (times[5 * steps] - times[steps]) / (4 * steps)
        out.append({"line_km": km, "window": window, "n_dof": res.n_dof, "window_shifts": res.window_shifts, "us_per_step": 1e6 * per_step, "fixed_s": times[steps] - steps * per_step, "real_time_factor": case.solver.time_step / per_step})
    return out


def sweep_efficiency(base, simulate_s, n_cases=100):
    """A sweep of ``n_cases`` reference cases (the speed varied a little) on the thread pool and
    on a local Dask cluster of processes, all cores: its wall time against the ideal
    ``n_cases x simulate / cores`` (cluster start-up and the per-case store included)."""
    from railvib.run.sweep import parse_vary, run_sweep

    v0 = base.train.speed
    axis = [parse_vary(f"train.speed={v0 - 0.05 * n_cases:.2f}:{v0 + 0.05 * (n_cases - 1) - 1e-9:.2f}:0.1")]
    cores = os.cpu_count() or 1
    # the ideal: each case's simulate (the reference's, scaled by its number of steps) on every core
    steps = sum(base.with_overrides({"train.speed": v}).n_steps for v in axis[0].values)
    ideal = simulate_s * steps / base.n_steps / cores
    out = {"cases": len(axis[0].values), "ideal_s": ideal}
    for scheduler in ("threads", "processes"):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            run_sweep(base, axis, workers=cores, scheduler=scheduler, store=str(Path(d) / "s.cases"))
            out[scheduler] = (time.perf_counter() - t0) / ideal
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--steps", type=int, default=4000, help="steps of each scaling run")
    ap.add_argument("--quick", action="store_true", help="fewer repeats and steps (a smoke run)")
    ap.add_argument("--out", default=str(HERE / "results" / "bench.json"))
    args = ap.parse_args()
    if args.quick:
        args.repeat, args.steps = 1, 500

    base = railvib.example_case()
    rows = []
    for law in sorted(railvib.CONTACT_LAWS):
        rows.append(row("reference", base.with_contact_law(law), args.repeat))
    for law in sorted(railvib.CONTACT_LAWS):
        rows.append(row("reference, one-sided", base.with_overrides({"contact.law": law, "contact.one_sided": True}), args.repeat))
    scaling = []
    for length in (100.0, 400.0, 1600.0):
        scaling.append(("track length", f"{length:g} m", full_train_case(base, length=length, vehicles=3, element_length=0.5, dt=1e-4, steps=args.steps)))
    for n in (1, 3, 8, 16):
        scaling.append(("vehicles", f"{n}", full_train_case(base, length=420.0, vehicles=n, element_length=0.5, dt=1e-4, steps=args.steps)))
    for el in (0.5, 0.25):
        scaling.append(("element length", f"{el:g} m", full_train_case(base, length=100.0, vehicles=3, element_length=el, dt=1e-4, steps=args.steps)))
    for dt in (1e-4, 5e-5):
        scaling.append(("time step", f"{dt:g} s", full_train_case(base, length=100.0, vehicles=3, element_length=0.5, dt=dt, steps=args.steps)))
    for group, label, case in scaling:
        r = row(f"{group}: {label}", case, args.repeat)
        r["group"] = group
        rows.append(r)

    rows.extend(integrator_rows(base, args.repeat))
    rows.extend(track_model_rows(args.repeat))
    irregular = base.with_overrides({"track.irregularity": {"kind": "psd", "spectrum": "fra-4", "min_wavelength": 1.5, "max_wavelength": 50.0}, "contact.one_sided": True})
    flat = base.with_overrides({"train.wheel_defects": [{"kind": "wheel-flat", "wheelset": 1, "length": 0.05}], "contact.one_sided": True})
    excitation_prep = {}
    for label, case in (("smooth, one-sided", base.with_overrides({"contact.one_sided": True})), ("FRA 4 irregularity, one-sided", irregular), ("50 mm wheel flat, one-sided", flat)):
        r = row(f"excitation: {label}", case, args.repeat)
        r["group"] = "excitation"
        rows.append(r)
        from railvib.excitation.irregularity import core_excitation

        t0 = time.perf_counter()
        for _ in range(args.repeat):
            core_excitation(case)
        excitation_prep[label] = (time.perf_counter() - t0) / args.repeat
    mc_seconds = None
    if not args.quick:
        from railvib.run.sweep import parse_vary, run_sweep

        t0 = time.perf_counter()
        run_sweep(irregular, [parse_vary("track.irregularity.seed=1:50:1")], workers=os.cpu_count())
        mc_seconds = time.perf_counter() - t0

    # the reference case side by side with the minimum per-step work in plain C
    ref = railvib.simulate(base)
    whole = whole_simulate_seconds(base, args.repeat)
    n_track = ref.n_dof - base.train.layout().n_dof
    n_wheels = ref.contact_force.shape[1]
    kernel = c_kernel_seconds(n_track, ref.n_steps, n_wheels, ref.column_dofs)
    step_bytes, step_flops = step_traffic(n_track, n_wheels, ref.column_dofs)
    bandwidth = read_bandwidth(step_bytes)
    # the same loop adds one double per 8 bytes read, in 32 independent chains: its rate is
    # also this machine's rate of independent additions
    add_rate = bandwidth / 8
    bound = max(step_bytes / bandwidth, step_flops / add_rate) * ref.n_steps
    assembly = {km: assembly_seconds(km, max(1, args.repeat // 2)) for km in ((1, 10) if args.quick else (1, 10, 100))}

    sweep = None if args.quick else sweep_efficiency(base, whole)
    window = window_rows(max(1, args.repeat - 2), max(args.steps, 1000))
    memory = {law: peak_memory_mb(law) for law in sorted(railvib.CONTACT_LAWS)}
    cli = cli_overhead(base, max(1, min(args.repeat, 3)))

    print(f"railvib {railvib.__version__} on {platform.processor() or platform.machine()}, Python {platform.python_version()}, {os.cpu_count()} CPUs")
    head = f"{'case':28s} {'law':34s} {'DOF':>6s} {'wheels':>6s} {'steps':>6s} {'solver s':>9s} {'us/step':>9s} {'us/DOF-step':>12s} {'Newton':>7s}"
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['case']:28s} {r['law']:34s} {r['n_dof']:6d} {r['n_wheelsets']:6d} {r['n_steps']:6d} {r['solver_s']:9.4f} {r['us_per_step']:9.2f} {r['us_per_dof_step']:12.4f} {r['newton_iterations_per_step']:7.2f}")
    for label, t in excitation_prep.items():
        print(f"excitation {label}: profiles prepared in Python in {t:.4f} s (support function, rolling-circle envelope, random profile)")
    print(
        f"reference case, whole railvib.simulate (assembly included): {whole:.4f} s; plain C kernel of the minimum per-step work "
        f"(cc -O3 -march=native, railvib's column support of {ref.column_dofs} DOF): {kernel:.4f} s; ratio {whole / kernel:.2f}"
    )
    print(
        f"physical bound of the reference step: {step_bytes / 1e3:.0f} kB and {step_flops / 1e3:.0f} kflop per step, read at {bandwidth / 1e9:.0f} GB/s "
        f"and added at {add_rate / 1e9:.0f} Gflop/s (this machine, a buffer that size, independent sums): {1e6 * bound / ref.n_steps:.2f} us per step, {bound:.4f} s a run; "
        f"railvib {whole / bound:.1f} x, the C kernel {kernel / bound:.1f} x (the substitutions are chains of dependent operations, which neither reaches the bound with)"
    )
    if mc_seconds is not None:
        print(f"Monte-Carlo sweep of the reference case over 50 seeds (FRA 4), {os.cpu_count()} threads: {mc_seconds:.1f} s")
    for km, t in assembly.items():
        print(f"assembly of a {km:g} km Winkler track (0.5 m elements, {int(km * 2000)} elements): {t:.4f} s")
    for law, mb in memory.items():
        print(f"peak memory, reference case, {law}: {mb:.0f} MB")
    print(f"command line: railvib --help {cli['help']:.2f} s; railvib run of the reference case (start-up, imports, run, {cli['file_mb']:.1f} MB NetCDF) {cli['run']:.2f} s = {cli['run'] / whole:.1f} x railvib.simulate")
    if sweep:
        print(
            f"{sweep['cases']}-case sweep of the reference case, {os.cpu_count()} cores: thread pool {sweep['threads']:.2f} x, local Dask cluster of processes "
            f"{sweep['processes']:.2f} x the ideal cases x simulate / cores ({sweep['ideal_s']:.1f} s)"
        )
    for w in window:
        print(
            f"16-car train (64 wheelsets), {w['line_km']:g} km line, {'co-moving window' if w['window'] else 'whole line modelled'}: {w['n_dof']} DOF, {w['us_per_step']:.1f} us/step, "
            f"real-time factor {w['real_time_factor']:.2f} at dt = 1e-4 s (one core), fixed cost {w['fixed_s']:.2f} s"
        )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"rows": rows, "whole_simulate_s": whole, "c_kernel_s": kernel, "simulate_to_kernel": whole / kernel, "assembly_s": {str(k): v for k, v in assembly.items()}, "monte_carlo_50_seeds_s": mc_seconds, "peak_memory_mb": memory, "cli_s": cli, "sweep_efficiency": sweep, "step_bytes": step_bytes, "step_flops": step_flops, "bandwidth_bytes_per_s": bandwidth, "physical_bound_s": bound, "add_rate_per_s": add_rate, "column_dofs": ref.column_dofs, "excitation_prep_s": excitation_prep, "window": window, "python": platform.python_version(), "cpus": os.cpu_count()}, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
