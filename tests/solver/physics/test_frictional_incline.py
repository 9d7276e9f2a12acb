"""Below the yield slope (tan theta < mu_s) the mu(I) layer of ``periodic-incline-2d``
(h = 5 cm, mode B, the frictional stress on) does not flow: a layer released at rest stays
at rest (largest speed below 1e-3 sqrt(g h) after 1 s, the issue's criterion) and a layer
started at 0.1 m/s stops (its mean speed below the same bound within 0.3 s, the Coulomb
deceleration g (mu_s cos theta - sin theta) stopping it in 0.19 s); with the scene's
symmetric pressure gradient, with the one corrected by the moment matrix, and with that
gradient, the corrected shear rate and the corrected viscous Laplacian together (the
operators of the analytic incline's benchmark). The analytic mu(I)
profile above the yield slope is measured by ``benchmarks/bench_mu_i_incline.py``
(docs/friction.md)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from solver.run import Simulation
from solver.scene import load_scene

DEPTH_M = 0.05
SLOPE_DEG = 18.0  # below atan(mu_s) = 20.9 deg for the glass-bead mu_s = 0.382
BOUND_M_PER_S = 1e-3 * math.sqrt(9.81 * DEPTH_M)


def layer(start_velocity_m_per_s: float, operators: tuple[str, str, str]) -> Simulation:
    gradient, shear_rate, laplacian = operators
    return Simulation(load_scene("periodic-incline-2d", [
        f"gravity.slope_deg={SLOPE_DEG}", "materials.liquid.density=1500", "materials.liquid.kinematic_viscosity=1e-6",
        "physics.frictional_stress=true", "frictional_stress.grain_diameter=5e-3",
        "frictional_stress.grain_density=2500", "numerics.d0=0.005", "numerics.sound_speed=15.0",
        "numerics.end_time=1.0", f"bodies.0.velocity=[{start_velocity_m_per_s}, 0.0]", f"scheme.gradient='{gradient}'",
        f"frictional_stress.shear_rate='{shear_rate}'", f"frictional_stress.laplacian='{laplacian}'"]))


def speeds(sim: Simulation) -> np.ndarray:
    s = sim.state
    n = s.n_active
    flow = s.is_fluid[:n].astype(bool)
    return np.sqrt((s.velocity[:2, :n][:, flow] ** 2).sum(0))


#: scheme.gradient, frictional_stress.shear_rate, frictional_stress.laplacian
OPERATORS = pytest.mark.parametrize("operators", [("symmetric", "mps", "mps"), ("corrected", "mps", "mps"),
                                                  ("corrected", "corrected", "corrected")])


@OPERATORS
def test_below_the_yield_slope_a_layer_at_rest_stays_at_rest(operators):
    sim = layer(0.0, operators)
    sim.run(1.0, handle_signals=False)
    largest = float(speeds(sim).max())
    assert largest < BOUND_M_PER_S, f"largest speed {largest:.2e} m/s after 1 s (bound {BOUND_M_PER_S:.2e})"


@OPERATORS
def test_below_the_yield_slope_a_moving_layer_stops(operators):
    sim = layer(0.1, operators)
    sim.run(0.3, handle_signals=False)
    mean = float(speeds(sim).mean())
    assert mean < BOUND_M_PER_S, f"mean speed {mean:.2e} m/s at 0.3 s (bound {BOUND_M_PER_S:.2e})"
