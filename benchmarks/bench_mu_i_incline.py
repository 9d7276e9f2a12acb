"""mu(I) steady uniform flow on a periodic incline (``periodic-incline-2d`` with the
frictional stress, mode B) against the analytic Bagnold profile
``u(z) = (2 I / (3 d)) sqrt(phi g cos theta) (h^(3/2) - (h - z)^(3/2))``, ``I`` fixed by the
slope: ``I = I0 (tan theta - mu_s) / (mu_2 - tan theta)`` (GDR MiDi 2004; Jop, Forterre &
Pouliquen 2006), ``phi`` the bulk over the grain density.

    python benchmarks/bench_mu_i_incline.py [--slope 24 26 28] [--d0 0.0025] [--end 8.0]
    python benchmarks/bench_mu_i_incline.py --convergence [--slope 26] [--end 8.0] [--layers 10 14 20]
    python benchmarks/bench_mu_i_incline.py ... --gradient corrected [--shear-rate corrected] [--out F]

``--gradient corrected``: the pressure gradient corrected by each particle's moment matrix
(``scheme.gradient = 'corrected'``) instead of the scene's symmetric form.
``--shear-rate corrected``: the frictional stress's shear rate from the velocity gradient
corrected by the moment matrix (``frictional_stress.shear_rate = 'corrected'``).

Per slope and output time: the layer-mean surface velocity against the analytic one, the
RMS of the normalised profile shape ``u/u_s`` against the analytic shape, the ratio of
the mid-depth pressure to the hydrostatic ``rho g cos(theta) (h - z)`` and to the overburden
of the particles above (their mass, not the surface height), and the local law: the
median over the layer interior (0.1 < z/h < 0.9) of ``mu(I) p / tau`` with ``I`` from the
shear rate the stress sees and ``tau = rho g sin(theta) (h - z)`` the stress a steady layer
carries. The profiles are taken every 0.5 s; the pressure and the local law every 0.01 s
over the second half of the run. Near the yield slope the profile is very sensitive to the pressure
(``I = I0 (mu - mu_s)/(mu_2 - mu)`` with ``mu = tau/p``); over the second half of the run the mean
and spread of each are summarised, and ``u_surface_ratio_from_pressure`` gives the analytic
surface velocity with ``p`` scaled by the mean overburden ratio over the analytic one: the
part of the miss that the pressure explains. Writes
``benchmarks/results/mu_i_incline.json``.

With ``--convergence``: the first slope at ``--layers`` particle layers over the 0.05 m
layer (default 10, 14, 20: d0 = 5, 3.57, 2.5 mm), the second-half means of the
surface-velocity ratio and the shape RMS through
:func:`workbench.studies.convergence.convergence` (observed order, extrapolation, GCI or
the oscillatory / finest-resolution bound), into
``benchmarks/results/mu_i_incline_convergence.json``, rewritten after each resolution.
"""
from __future__ import annotations

import argparse
import json
import math
import platform
import sys
from pathlib import Path

import numpy as np

#: the pressure and the local law are sampled this often over the second half of a run
#: (the weakly compressible pressure of one snapshot is noisy)
PRESSURE_SAMPLE_S = 0.01
MU_S, MU_2, I0, GRAIN_D_M, BULK_KG_M3, GRAIN_KG_M3, DEPTH_M, G = 0.382, 0.644, 0.279, 5e-3, 1500.0, 2500.0, 0.05, 9.81
#: m/s, the weakly compressible sound speed of the runs unless --sound-speed says otherwise
SOUND_SPEED_M_PER_S = 15.0


def inertial_number(mu: float) -> float:
    """``I`` at which ``mu(I) = mu`` (0 below ``mu_s``)."""
    return I0 * max(mu - MU_S, 0.0) / (MU_2 - mu)


def operator_checks(sim, full_density) -> dict:
    """The operators on the sheared arrangement at the end of a run, each applied to a
    field whose answer is known, as the mean over the particles of the layer's interior
    (0.1 < z/h < 0.9) of computed / exact (1 on a lattice): the shear rate the stress sees of
    ``u = z``, the viscous Laplacian of ``z^2`` (across the bed) and of ``cos(2 pi x / L)``
    (along it), and the scene's pressure gradient of ``p = h - z``."""
    from solver.kernels import operators as ops
    from solver.kernels.stress import shear_rate

    integ = sim.integrator
    s, nb, c = sim.state, integ.neighbours, integ.constants
    n = s.n_active
    flow = s.is_fluid[:n] == 1
    x, z = s.position[0, :n].copy(), s.position[1, :n].copy()
    top = float(z[flow].max()) + sim.scene.numerics.d0_m / 2
    bulk = flow & (z > 0.1 * top) & (z < 0.9 * top)
    period = sim.scene.domain.max_m[0] - sim.scene.domain.min_m[0]
    out = {}
    vel = np.zeros((3, s.capacity))
    vel[0, :n] = z
    rate = np.zeros(s.capacity)
    shear_rate(vel, s.position, n, nb.table, nb.count, c.re_m, c.dimension / c.n0, s.viscous_partner, s.is_fluid,
               rate, nb.period, full_density)
    out["shear_rate_of_u_equal_z"] = float(rate[:n][bulk].mean())
    field, lap = np.zeros(s.capacity), np.zeros(s.capacity)
    field[:n] = z ** 2
    ops.laplacian_scalar(field, s.position, n, nb.table, nb.count, c.re_m, c.laplacian_coefficient,
                         ops.LAPLACIAN_STANDARD, s.not_dummy, s.is_fluid, lap, nb.period)
    out["laplacian_across_bed"] = float((lap[:n][bulk] / 2.0).mean())
    k = 2.0 * np.pi / period
    field[:n] = np.cos(k * x)
    ops.laplacian_scalar(field, s.position, n, nb.table, nb.count, c.re_m, c.laplacian_coefficient,
                         ops.LAPLACIAN_STANDARD, s.not_dummy, s.is_fluid, lap, nb.period)
    strong = bulk & (np.abs(field[:n]) > 0.5)
    out["laplacian_along_bed"] = float((lap[:n][strong] / (-k * k * field[:n][strong])).mean())
    tensor = integ.physics.diffusion.laplacian_tensor(s, nb, c, np.where(s.is_fluid[:n] == 1, 0, -1), {})
    if tensor is not None:  # the implicit step's corrected Laplacian, its partners and pair weights
        out["laplacian_across_bed_corrected"], out["laplacian_along_bed_corrected"] = _corrected_laplacian_checks(
            s, nb, c, tensor, bulk, z, x, k)
    field[:n] = top - z
    integ.pressure_gradient(field, integ.gradient_code, s.live)
    out["pressure_gradient_across_bed"] = float(-s.gradient[1, :n][bulk].mean())
    return out


def _corrected_laplacian_checks(s, nb, c, tensor, bulk, z, x, k):
    """The implicit step's corrected Laplacian (its pair weights ``w (e^T A_i e + e^T A_j e) / 2``
    between fluid particles, ``w e^T A_i e`` to a wall, over the viscous partners) of ``z^2``
    and ``cos(k x)`` at the layer's interior: computed / exact, means."""
    from solver.kernels.weight import weight_array

    across, along = [], []
    for i in np.flatnonzero(bulk):
        js = nb.table[i, :nb.count[i]].astype(np.int64)
        js = js[s.viscous_partner[js] == 1]
        d = s.position[:, js] - s.position[:, i:i + 1]
        d[0] -= nb.period[0] * np.rint(d[0] / nb.period[0]) if nb.period is not None and nb.period[0] > 0 else 0.0
        r2 = (d * d).sum(0)
        keep = (r2 > 0) & (r2 < c.re_m ** 2)
        js, d, r2 = js[keep], d[:, keep], r2[keep]

        def g(m):
            t = tensor[:, m]
            return (t[0] * d[0] ** 2 + t[1] * d[1] ** 2 + t[2] * d[2] ** 2
                    + 2 * (t[3] * d[0] * d[1] + t[4] * d[0] * d[2] + t[5] * d[1] * d[2])) / r2

        pair = np.where(s.is_fluid[js] == 1, 0.5 * (g(i) + g(js)), g(i)) * weight_array(np.sqrt(r2), c.re_m)
        zi, zj = s.position[1, i], s.position[1, js]
        across.append(c.laplacian_coefficient * (pair * (zj ** 2 - zi ** 2)).sum() / 2.0)
        fi, fj = np.cos(k * s.position[0, i]), np.cos(k * s.position[0, js])
        if abs(fi) > 0.5:
            along.append(c.laplacian_coefficient * (pair * (fj - fi)).sum() / (-k * k * fi))
    return float(np.mean(across)), float(np.mean(along))


def run(slope_deg: float, d0: float, end_s: float, gradient: str = "symmetric", shear_rate: str = "mps",
        laplacian: str = "mps", sound_speed: float = SOUND_SPEED_M_PER_S) -> dict:
    from solver.kernels.stress import shear_rate as shear_rate_kernel
    from solver.run import Simulation
    from solver.scene import load_scene

    tan = math.tan(math.radians(slope_deg))
    inertial = inertial_number(tan)
    phi = BULK_KG_M3 / GRAIN_KG_M3
    scale = 2 * inertial / (3 * GRAIN_D_M) * math.sqrt(phi * G * math.cos(math.radians(slope_deg)))
    over = [f"gravity.slope_deg={slope_deg}", f"materials.liquid.density={BULK_KG_M3}",
            "materials.liquid.kinematic_viscosity=1e-6", "physics.frictional_stress=true",
            f"frictional_stress.grain_diameter={GRAIN_D_M}", f"frictional_stress.grain_density={GRAIN_KG_M3}",
            f"frictional_stress.mu_s={MU_S}", f"frictional_stress.mu_2={MU_2}", f"frictional_stress.i0={I0}",
            f"numerics.end_time={end_s}", f"numerics.d0={d0}", f"numerics.sound_speed={sound_speed}",
            f"scheme.gradient='{gradient}'", f"frictional_stress.shear_rate='{shear_rate}'",
            f"frictional_stress.laplacian='{laplacian}'"]
    scene = load_scene("periodic-incline-2d", over)
    sim = Simulation(scene)
    s = sim.state
    rows, dense, scatter = [], [], {}
    cos, sin = math.cos(math.radians(slope_deg)), math.sin(math.radians(slope_deg))
    width = scene.domain.max_m[0] - scene.domain.min_m[0]
    nb, c = sim.integrator.neighbours, sim.integrator.constants
    # the shear rate as the frictional stress computes it
    friction = next(term for term in sim.integrator.physics.viscosity_terms if hasattr(term, "corrected_beta"))
    full_density = None if friction.corrected_beta is None else friction.corrected_beta * c.n0
    for t in np.arange(PRESSURE_SAMPLE_S, end_s + 1e-9, PRESSURE_SAMPLE_S):
        sim.run(float(t), handle_signals=False)
        profile = abs(t / 0.5 - round(t / 0.5)) < 1e-6
        if not profile and t <= end_s / 2 + 1e-9:
            continue
        n = s.n_active
        flow = s.is_fluid[:n].astype(bool)
        z, u, p = s.position[1, :n][flow], s.velocity[0, :n][flow], s.pressure[:n][flow]
        top = float(z.max()) + d0 / 2
        layer = np.floor(z / d0).astype(int)
        levels = np.unique(layer)
        zc = (levels + 0.5) * d0
        mid = np.abs(z - top / 2) < 1.5 * d0
        above = len(z) - 1 - np.argsort(np.argsort(z))  # particles higher than each
        overburden = (above + 0.5) * d0 ** 2 * BULK_KG_M3 * G * cos / width
        rate = np.zeros(n)
        shear_rate_kernel(s.velocity, s.position, n, nb.table, nb.count, c.re_m, c.dimension / c.n0,
                          s.viscous_partner, s.is_fluid, rate, nb.period, full_density)
        rate = rate[flow]
        if t > end_s / 2 + 1e-9:
            for k, zk in zip(levels, zc):
                if 0.1 < zk / top < 0.9:
                    sums = scatter.setdefault(int(k), np.zeros(3))
                    sums += (rate[layer == k].sum(), (1.0 / np.hypot(rate[layer == k], 1e-3)).sum(),
                             np.count_nonzero(layer == k))
        loaded = p > 0.0  # the law is undefined without pressure
        i_seen = rate[loaded] * GRAIN_D_M / np.sqrt(p[loaded] / GRAIN_KG_M3)
        law = np.full(p.size, np.nan)
        law[loaded] = ((MU_S + (MU_2 - MU_S) * i_seen / (I0 + i_seen)) * p[loaded]
                       / (BULK_KG_M3 * G * sin * (top - z[loaded])))
        interior = [k for k, zk in zip(levels, zc) if 0.1 < zk / top < 0.9]
        law_layers = [float(np.nanmean(law[layer == k])) for k in interior if np.isfinite(law[layer == k]).any()]
        overburden_ratio = float(p[mid].mean() / overburden[mid].mean())
        if t > end_s / 2 + 1e-9:
            dense.append((overburden_ratio, float(np.median(law_layers)) if law_layers else math.nan))
        if not profile:
            continue
        mean_u = np.array([u[layer == k].mean() for k in levels])
        analytic = scale * (top ** 1.5 - np.clip(top - zc, 0.0, None) ** 1.5)
        hydro = BULK_KG_M3 * G * cos * (top - z[mid])
        rows.append({"time_s": sim.time_s, "u_surface_m_per_s": float(mean_u[-1]),
                     "u_surface_analytic_m_per_s": float(analytic[-1]),
                     "u_surface_ratio": float(mean_u[-1] / analytic[-1]),
                     "shape_rms": float(np.sqrt(np.mean((mean_u / mean_u[-1] - analytic / analytic[-1]) ** 2))),
                     "mid_depth_pressure_over_hydrostatic": float(p[mid].mean() / hydro.mean()),
                     "mid_depth_pressure_over_overburden": overburden_ratio})
        print(f"{slope_deg} deg t={sim.time_s:.1f}: u_s {mean_u[-1]:.3f} / {analytic[-1]:.3f} m/s, "
              f"shape RMS {rows[-1]['shape_rms']:.3f}, p/p_hydro {rows[-1]['mid_depth_pressure_over_hydrostatic']:.3f}, "
              f"p/overburden {overburden_ratio:.3f}", flush=True)
    late = [r for r in rows if r["time_s"] > end_s / 2 + 1e-9]
    summary = {key: {"mean": float(np.mean([r[key] for r in late])), "std": float(np.std([r[key] for r in late]))}
               for key in ("u_surface_ratio", "shape_rms")}
    ratios, laws = np.array(dense).T
    summary["mid_depth_pressure_over_overburden"] = {"mean": float(ratios.mean()), "std": float(ratios.std()),
                                                     "samples": int(ratios.size)}
    summary["local_law_ratio_median"] = {"mean": float(np.nanmean(laws)), "std": float(np.nanstd(laws)),
                                         "samples": int(np.isfinite(laws).sum())}
    summary["u_surface_ratio_from_pressure"] = inertial_number(tan / float(ratios.mean())) / inertial
    summary["window_s"] = [late[0]["time_s"], late[-1]["time_s"]] if late else []
    # the viscosity mu p / |gamma_dot| of a shear rate that scatters about its mean (between
    # particles and in time) is larger than mu p / mean: <|gamma_dot|> <1/|gamma_dot|> over a
    # particle layer's samples of the second half, for each layer of the interior (1 without scatter)
    factors = [sums[0] * sums[1] / sums[2] ** 2 for sums in scatter.values()]
    summary["shear_rate_scatter_factor"] = {"mean": float(np.mean(factors)), "min": float(np.min(factors)),
                                            "max": float(np.max(factors))}
    summary["operators"] = operator_checks(sim, full_density)
    return {"slope_deg": slope_deg, "inertial_number": inertial, "d0_m": d0, "depth_m": DEPTH_M,
            "sound_speed_m_per_s": sound_speed, "gradient": gradient,
            "shear_rate": shear_rate, "laplacian": laplacian,
            "series": rows,
            "second_half": summary}


def convergence_study(slope_deg: float, end_s: float, layer_counts, out: Path, version: str,
                      gradient: str = "symmetric", shear_rate: str = "mps", laplacian: str = "mps",
                      sound_speed: float = SOUND_SPEED_M_PER_S) -> None:
    """:func:`run` at each of ``layer_counts`` layers; the convergence of the second-half
    means into ``out``, rewritten after each resolution (a stopped study keeps what it
    finished)."""
    import time

    from workbench.studies.convergence import convergence

    rows = []
    for layers in layer_counts:
        t0 = time.perf_counter()
        r = run(slope_deg, DEPTH_M / layers, end_s, gradient, shear_rate, laplacian, sound_speed)
        rows.append({"layers": layers, "d0_m": r["d0_m"], "wall_s": round(time.perf_counter() - t0, 1),
                     **{k: r["second_half"][k] for k in ("u_surface_ratio", "shape_rms",
                                                         "mid_depth_pressure_over_overburden",
                                                         "u_surface_ratio_from_pressure", "window_s",
                                                         "shear_rate_scatter_factor", "operators")}})
        print(f"{layers} layers: u_s ratio {rows[-1]['u_surface_ratio']['mean']:.4f} "
              f"+- {rows[-1]['u_surface_ratio']['std']:.4f}, shape RMS {rows[-1]['shape_rms']['mean']:.4f} "
              f"({rows[-1]['wall_s']} s)", flush=True)
        conv = []
        if len(rows) >= 2:
            h = np.array([r["d0_m"] for r in rows])
            for key in ("u_surface_ratio", "shape_rms"):
                c = convergence(h, np.array([r[key]["mean"] for r in rows]))
                conv.append({"quantity": key, **c.record()})
                print(f"  {key}: order {c.order:.3g}, extrapolated {c.extrapolated:.4g}, basis {c.basis}, "
                      f"discretisation error {c.discretisation_error()} {c.notes}", flush=True)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"benchmark": "mu(I) incline, convergence", "code_version": version,
                                   "machine": platform.platform(), "python": sys.version.split()[0],
                                   "slope_deg": slope_deg, "end_s": end_s, "sound_speed_m_per_s": sound_speed,
                                   "gradient": gradient,
                                   "shear_rate": shear_rate, "laplacian": laplacian, "inertial_number":
                                   inertial_number(math.tan(math.radians(slope_deg))), "runs": rows,
                                   "convergence": conv}, indent=1))
        print(f"wrote {out}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--slope", type=float, nargs="+", default=[24.0, 26.0, 28.0])
    parser.add_argument("--d0", type=float, default=0.0025)
    parser.add_argument("--end", type=float, default=8.0)
    parser.add_argument("--out", type=Path, default=None,
                        help="JSON written (default results/mu_i_incline.json, with --convergence "
                             "results/mu_i_incline_convergence.json)")
    parser.add_argument("--convergence", action="store_true",
                        help="the first slope at --layers layers, with the observed order")
    parser.add_argument("--layers", type=int, nargs="+", default=[10, 14, 20],
                        help="particle layers over the 0.05 m layer, with --convergence")
    parser.add_argument("--gradient", default="symmetric", choices=["symmetric", "corrected"],
                        help="scheme.gradient: the scene's symmetric form, or corrected by the moment matrix")
    parser.add_argument("--shear-rate", default="mps", choices=["mps", "corrected"],
                        help="frictional_stress.shear_rate: the MPS velocity gradient, or corrected by the "
                             "moment matrix")
    parser.add_argument("--laplacian", default="mps", choices=["mps", "corrected"],
                        help="frictional_stress.laplacian: the implicit viscous step's standard Laplacian, or its "
                             "pair weights corrected by the fourth moments")
    parser.add_argument("--sound-speed", type=float, default=SOUND_SPEED_M_PER_S,
                        help="numerics.sound_speed, m/s (default %(default)s; 7.0 is 10 sqrt(g h) of the 5 cm layer, "
                             "Monaghan's rule of a 1 %% density variation)")
    args = parser.parse_args()
    from workbench.io.provenance import code_version

    results = Path(__file__).parent / "results"
    if args.convergence:
        convergence_study(args.slope[0], args.end, args.layers, args.out or results / "mu_i_incline_convergence.json",
                          code_version(), args.gradient, args.shear_rate, args.laplacian, args.sound_speed)
        return
    args.out = args.out or results / "mu_i_incline.json"

    runs = [run(slope, args.d0, args.end, args.gradient, args.shear_rate, args.laplacian, args.sound_speed)
            for slope in args.slope]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"benchmark": "mu(I) incline", "code_version": code_version(),
                                    "machine": platform.platform(), "python": sys.version.split()[0],
                                    "mu_s": MU_S, "mu_2": MU_2, "i0": I0, "grain_diameter_m": GRAIN_D_M,
                                    "runs": runs}, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
