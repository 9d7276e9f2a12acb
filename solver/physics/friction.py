"""The frictional (quasi-static) stress and the implicit viscous step it needs.

- :class:`JopForterrePouliquen2006MuI`: ``tau = mu(I) p`` (GDR MiDi 2004; Jop, Forterre &
  Pouliquen 2006), ``mu(I) = mu_s + (mu_2 - mu_s) I / (I0 + I)``,
  ``I = |gamma_dot| d / sqrt(p / rho_grain)``;
- :class:`TakahashiTsujimoto1997SkeletonStress`: ``tau = tan(phi) p_s`` with the skeleton's
  share of the pressure ``p_s = p ((C - C3)/(C* - C3))^(1/5)`` above ``C3`` — the
  quasi-static part of the report's constitutive framework that the report leaves out.

Both add ``min(mu_eff p_eff / (rho sqrt(|gamma_dot|^2 + lambda^2)), nu_max)`` to the
viscosity of their particles (one kernel, :func:`solver.kernels.stress.frictional_viscosity`):
the fluid particles of the explicit mode's mixture, the solid particles of mode A. ``p_eff``
is the particle pressure of the last step less the pore fluid's hydrostatic pressure
(:meth:`_Friction.pore_pressure`; ``pore_fluid_density``: by default mode A's liquid and 0,
the whole pressure, in mode B), clipped at 0 (0 at the free surface). At rest the
viscosity is ``mu p / (rho lambda)`` (or ``nu_max``): a material below its yield creeps at a
shear rate of about ``lambda tan(slope) / mu_s``.

Such viscosities make the explicit viscous step's limit ``dt <= C d0^2 / nu`` vanish, so with
the frictional stress on the viscous term is integrated implicitly
(:class:`ImplicitViscousDiffusion`): after the predictor, ``(I - dt L_nu) u = u*`` is solved
for the moving particles with conjugate gradients (a compiled Jacobi-preconditioned loop
first, an AMG preconditioner when that needs more than ``JACOBI_MAX_ITERATIONS``), and the
positions follow the change of velocity.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from solver.kernels import explicit as explicit_kernels
from solver.kernels import stress as stress_kernels
from solver.kernels import viscous_matrix as vm
from solver.lattice import MpsConstants
from solver.neighbours import NeighbourList
from solver.pressure_solvers import PressureSolverRunner
from solver.scene import FrictionalStress, FrictionModel, PressureSolver, Scene, ShearRate, WallVelocity
from solver.state import ParticleState

#: relative residual of the implicit viscous solve (velocities to about 1e-6 of their scale)
VISCOUS_RTOL = 1.0e-6
VISCOUS_MAX_ITERATIONS = 500
#: iterations of the compiled Jacobi-preconditioned CG tried first (cheap per iteration);
#: a system that needs more goes to the AMG-preconditioned CG
JACOBI_MAX_ITERATIONS = 200


#: width of the columns in which the pore pressure's stacks are found, in d0: two particles
#: of a lattice layer per column, so that a disordered flow leaves no false gaps
PORE_COLUMN_WIDTH_OVER_D0 = 2.0
_NO_PORE_PRESSURE = np.zeros(1)


@dataclass(frozen=True)
class _Friction:
    parameters: FrictionalStress
    solids_only: bool = False  # mode A: the solid phase carries the skeleton
    #: m/s^2, gravity along the scene's down axis (y in 2D): with
    #: ``parameters.pore_fluid_density_kg_per_m3``, the pore water's hydrostatic pressure
    gravity_normal_m_per_s2: float = 0.0
    #: with ``shear_rate = 'corrected'``: the beta of the number density ``beta n0`` from
    #: which the shear rate is that of the velocity gradient corrected by the moment matrix;
    #: None: the MPS velocity gradient
    corrected_beta: float | None = None
    _work: dict = field(default_factory=dict, compare=False, repr=False)

    model_code = stress_kernels.FRICTION_MU_I

    def update(self, state: ParticleState, neighbours: NeighbourList, constants: MpsConstants) -> None:
        p = self.parameters
        targets = state.is_solid if self.solids_only else state.is_fluid
        if self.solids_only and state.concentration is not None:
            concentration = state.concentration
        else:
            concentration = np.array([p.concentration])
        stress_kernels.frictional_viscosity(
            state.velocity, state.position, state.pressure, self.pore_pressure(state, constants), state.density,
            concentration, state.n_active,
            neighbours.table, neighbours.count, constants.re_m, constants.dimension / constants.n0,
            state.viscous_partner, targets, state.is_moving, self.model_code, p.friction_coefficient_static(),
            p.mu_2, p.i0, p.grain_diameter_m, p.grain_density_kg_per_m3, p.threshold_concentration, p.max_concentration,
            p.regularisation_shear_rate_per_s, p.max_viscosity_m2_per_s, state.viscosity, neighbours.period,
            None if self.corrected_beta is None else self.corrected_beta * constants.n0,
        )

    def pore_pressure(self, state: ParticleState, constants: MpsConstants) -> np.ndarray:
        """Pa: the hydrostatic pressure of the pore water at each particle, under the top of
        its stack of fluid and solid particles in columns of ``PORE_COLUMN_WIDTH_OVER_D0`` d0
        across the scene's up axis (:func:`solver.kernels.stress.hydrostatic_pore_pressure`),
        gaps wider than ``re`` ending a stack; one 0 for a dry skeleton."""
        rho_pore = self.parameters.pore_fluid_density_kg_per_m3
        if rho_pore == 0.0 or self.gravity_normal_m_per_s2 == 0.0:
            return _NO_PORE_PRESSURE
        n = state.n_active
        if self._work.get("capacity", 0) < state.capacity:
            self._work.update(capacity=state.capacity, pore=np.zeros(state.capacity))
        pore = self._work["pore"]
        pore[:n] = 0.0
        members = np.flatnonzero(state.is_fluid[:n])
        up = constants.dimension - 1
        height = state.position[up, members]
        width = PORE_COLUMN_WIDTH_OVER_D0 * constants.d0_m
        column = np.floor(state.position[0, members] / width).astype(np.int64)
        if up == 2:  # 3D: columns over the (x, y) plane, numbered row by row
            row = np.floor(state.position[1, members] / width).astype(np.int64)
            if members.size:
                row -= row.min()
                column = (column - column.min()) * (int(row.max()) + 1) + row
        order = np.lexsort((height, column))
        values = np.empty(members.size)
        stress_kernels.hydrostatic_pore_pressure(height, order, column, constants.re_m, rho_pore,
                                                    self.gravity_normal_m_per_s2, values)
        pore[members] = values
        return pore


@dataclass(frozen=True)
class JopForterrePouliquen2006MuI(_Friction):
    """mu(I) rheology as a regularised viscosity."""

    model_code = stress_kernels.FRICTION_MU_I


@dataclass(frozen=True)
class TakahashiTsujimoto1997SkeletonStress(_Friction):
    """Quasi-static skeleton stress ``tan(phi) p_s`` as a regularised viscosity."""

    model_code = stress_kernels.FRICTION_SKELETON


def friction_term(scene: Scene, solids_only: bool, gravity) -> _Friction:
    """The frictional term of the scene's ``frictional_stress.model``; the component of
    ``gravity`` (the physics set's term, or None) down the scene's up axis loads the pore
    fluid; ``frictional_stress.shear_rate`` says whether the shear rate is corrected (from
    ``numerics.beta n0`` of number density on, as the corrected pressure gradient)."""
    parameters = scene.frictional_stress
    kind = (JopForterrePouliquen2006MuI if parameters.model is FrictionModel.MU_I
            else TakahashiTsujimoto1997SkeletonStress)
    down = -gravity.vector_m_per_s2[scene.dimension - 1] if gravity is not None else 0.0
    beta = scene.numerics.beta if parameters.shear_rate is ShearRate.CORRECTED else None
    return kind(parameters, solids_only, down, beta)


@dataclass
class ImplicitViscousDiffusion:
    """``nu Lap u`` (the standard Laplacian, eq. 15, whatever ``scheme.laplacian`` says;
    with ``corrected_beta`` its pair weights corrected by the fourth moments) integrated by
    backward Euler after the predictor (module docstring); nothing in the predictor's
    explicit acceleration."""

    wall_velocity: WallVelocity = WallVelocity.ZERO
    #: the mirrored wall velocity is taken from the velocities before the solve, an explicit
    #: boundary value: it is used while the step's largest ``nu dt`` (m^2) stays within the
    #: explicit viscous limit ``viscous_number d0^2``, where such a value is stable; beyond,
    #: it overshoots and drives the particles next to a floor into its lattice, and the walls
    #: enter at their own velocity
    mirrored_up_to_nu_dt_m2: float = math.inf
    #: with ``frictional_stress.laplacian = 'corrected'``: the beta of the number density
    #: ``beta n0`` from which a row's pair weights are corrected by its fourth moments
    #: (:func:`solver.kernels.viscous_matrix.laplacian_tensors`); None: the standard Laplacian
    corrected_beta: float | None = None
    implicit = True
    _runner: PressureSolverRunner = field(
        default_factory=lambda: PressureSolverRunner(PressureSolver.CG_AMG, VISCOUS_RTOL, VISCOUS_MAX_ITERATIONS))
    iterations: int = 0  # of the last solve, summed over the components
    #: (3, ids) m/s: the velocity change of the last solve per particle id, the next first
    #: guess (it changes slowly in a developed flow)
    _increment: np.ndarray = field(default_factory=lambda: np.zeros((3, 0)))
    _work: dict = field(default_factory=dict)
    _no_gradient: np.ndarray = field(default_factory=lambda: np.zeros((3, 0)))

    def accelerate(self, state: ParticleState, neighbours: NeighbourList, constants: MpsConstants) -> None:
        state.acceleration[:, : state.n_active] = 0.0

    def after_predict(self, state: ParticleState, neighbours: NeighbourList, constants: MpsConstants,
                      dt: float, pressure_gradient: np.ndarray | None = None) -> None:
        """Solve the implicit viscous step for the moving fluid particles and move them by
        ``dt`` times their change of velocity. With ``pressure_gradient`` (the last step's,
        Pa/m) the step diffuses ``u* - dt grad p / rho`` and hands the pressure part back
        to the corrector: ``u = (I - dt L_nu)^-1 (u* - dt grad p / rho) + dt grad p / rho``,
        so that a layer whose pressure balances gravity sees no viscous change."""
        n = state.n_active
        buffers = self._buffers(state.capacity, 1 + int(state.particle_id[:n].max()))
        row_of, selected, indptr = buffers["row_of"], buffers["selected"], buffers["indptr"]
        count, largest_nu = vm.select_rows(state.is_fluid, state.is_moving, state.viscosity, n, neighbours.count,
                                           row_of, selected, indptr)
        if count == 0:
            return
        selected = selected[:count]
        ids = state.particle_id[selected]
        held, before, solution = (buffers[name][:, :count] for name in ("held", "before", "solution"))
        vm.gather_rows(state.velocity, pressure_gradient if pressure_gradient is not None else self._no_gradient,
                       state.density, dt, selected, ids, self._increment, count, held, before, solution)
        wall_vel = state.velocity
        if self.wall_velocity is WallVelocity.MIRRORED and dt * largest_nu <= self.mirrored_up_to_nu_dt_m2:
            wall_vel = state.viscous_velocity
            explicit_kernels.wall_velocity_mirrored(
                state.velocity, state.position, n, neighbours.table, neighbours.count, constants.re_m,
                state.is_fluid, state.no_slip_wall, wall_vel, neighbours.period)
        room = int(indptr[count])
        if buffers["indices"].size < room:
            buffers["indices"] = np.empty(2 * room, np.int64)
            buffers["data"] = np.empty(2 * room)
        indptr, row_end, indices, data = indptr[: count + 1], buffers["row_end"][:count], buffers["indices"], buffers["data"]
        rhs = buffers["rhs"][:, :count]
        rhs[2] = 0.0
        coefficient = constants.laplacian_coefficient  # the standard Laplacian, eq. (15)
        tensor = self.laplacian_tensor(state, neighbours, constants, row_of, buffers)
        vm.assemble(state.velocity, wall_vel, state.viscosity, state.is_fluid, state.position, n, neighbours.table,
                    neighbours.count, constants.re_m, coefficient, dt, state.viscous_partner, row_of, indptr,
                    row_end, indices, data, rhs, neighbours.period, tensor)
        dimension = constants.dimension  # a 2D run's third row stays 0
        taken = buffers["taken"]
        vm.jacobi_cg(indptr, row_end, indices, data, rhs, solution, dimension, VISCOUS_RTOL, JACOBI_MAX_ITERATIONS,
                     *(buffers[name][:, :count] for name in ("r", "z", "p", "ap")), taken)
        stiff = [c for c in range(dimension) if taken[c] > JACOBI_MAX_ITERATIONS]
        if stiff:  # too stiff for the diagonal: the AMG-preconditioned solve
            compact = np.zeros(count + 1, np.int64)
            np.cumsum(row_end - indptr[:-1], out=compact[1:])
            matrix_indices = np.empty(compact[-1], np.int64)
            matrix_data = np.empty(compact[-1])
            vm.compact_rows(indptr, row_end, indices, data, compact, matrix_indices, matrix_data)
            matrix = sp.csr_matrix((matrix_data, matrix_indices, compact), shape=(count, count))
            for c in stiff:
                solution[c], stats = self._runner.solve(matrix, rhs[c], before[c], ids=ids)
                taken[c] = JACOBI_MAX_ITERATIONS + stats.iterations
        self.iterations = int(taken[:dimension].sum())
        vm.scatter_rows(state.velocity, state.position, dt, selected, ids, count, dimension, held, before, solution,
                        self._increment)

    def laplacian_tensor(self, state: ParticleState, neighbours: NeighbourList, constants: MpsConstants,
                          row_of: np.ndarray, buffers: dict) -> np.ndarray | None:
        """The rows' corrections of the Laplacian's pair weights (None: the standard
        Laplacian), over the same partners as the matrix."""
        if self.corrected_beta is None:
            return None
        n = state.n_active
        if buffers.get("tensor") is None or buffers["tensor"].shape[1] < state.capacity:
            buffers.update(tensor=np.zeros((6, state.capacity)), moments=np.zeros((state.capacity, 15)),
                           weight_sum=np.zeros(state.capacity))
        rows = (row_of[:n] >= 0).astype(np.uint8)
        vm.fourth_moments(state.position, n, neighbours.table, neighbours.count, constants.re_m,
                          state.viscous_partner, rows, buffers["moments"], buffers["weight_sum"], neighbours.period)
        vm.laplacian_tensors(buffers["moments"], buffers["weight_sum"], n, rows, self.corrected_beta * constants.n0,
                             2.0 / constants.laplacian_coefficient, constants.dimension, buffers["tensor"])
        return buffers["tensor"]

    def _buffers(self, capacity: int, ids: int) -> dict[str, np.ndarray]:
        """Work arrays of the solve, kept between steps (grown with the state and the ids)."""
        if self._work.get("capacity", 0) < capacity:
            self._work = {"capacity": capacity, "row_of": np.empty(capacity, np.int64),
                          "selected": np.empty(capacity, np.int64), "indptr": np.empty(capacity + 1, np.int64),
                          "row_end": np.empty(capacity, np.int64), "taken": np.zeros(3, np.int64),
                          "indices": np.empty(0, np.int64), "data": np.empty(0),
                          **{name: np.zeros((3, capacity)) for name in
                             ("held", "before", "solution", "rhs", "r", "z", "p", "ap")}}
        if self._increment.shape[1] < ids:
            grown = np.zeros((3, 2 * ids))
            grown[:, : self._increment.shape[1]] = self._increment
            self._increment = grown
        return self._work
