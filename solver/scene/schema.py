"""The scene schema: option enums, the frozen dataclasses a scene loads into, and the
constants of the format (allowed ranges, output fields, presets of the explicit scheme).

Every key, its unit, default and allowed values are documented in ``docs/scenes.md``;
``solver.scene.parser`` turns a TOML file into these objects.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping

import numpy as np


class SceneError(ValueError):
    """A scene (or an override) is invalid; the message names key, value and allowed values."""


# ----------------------------------------------------------------------------- enums
class Mode(enum.Enum):
    EXPLICIT = "explicit"  # mode B, weakly compressible (report 2.2)
    SEMI_IMPLICIT = "semi-implicit"  # mode A, projection method (report 2.1)


class Variant(enum.Enum):
    """Preset of the explicit scheme's options; individual options override it."""

    REPORT = "report"  # the report's plain scheme
    STABILISED = "stabilised"  # the stabilising options (docs/solver.md), all on


class DensityModel(enum.Enum):
    GEOMETRIC = "geometric"  # n_i = sum_j w(r_ij) from positions (report)
    CONTINUITY = "continuity"  # Dn/Dt = -n div u + diffusion


class GradientModel(enum.Enum):
    STANDARD = "standard"  # eq. (14), p_j - p_hat_i
    CMPS = "cmps"  # eq. (4), (p_i + p_j) - (p_hat_i + p_hat_j)
    SYMMETRIC = "symmetric"  # (p_i + p_j): momentum-conserving, exact on the lattice
    # the symmetric form times the inverse moment matrix (Khayyer & Gotoh 2011) where the
    # neighbourhood is full: exact for a linear field on a stretched (anisotropic) lattice too
    CORRECTED = "corrected"


class LaplacianModel(enum.Enum):
    STANDARD = "standard"  # eq. (15)
    HIGHER_ORDER = "higher-order"  # eq. (6) in 2D / (17) in 3D as printed
    HIGHER_ORDER_NORMALISED = "higher-order-normalised"  # HL scaled to be exact on the lattice


class WallPressure(enum.Enum):
    EOS = "eos"  # wall particles take the equation of state of their own number density
    EXTRAPOLATED = "extrapolated"  # hydrostatic extrapolation from fluid neighbours (Adami 2012)


class InitialPressure(enum.Enum):
    ZERO = "zero"  # particles start on the lattice at n = n0, p = 0
    HYDROSTATIC = "hydrostatic"  # continuity density only: n, p of the hydrostatic state


class WallVelocity(enum.Enum):
    ZERO = "zero"  # no-slip wall particles enter the viscous term at rest (the report)
    MIRRORED = "mirrored"  # at 2 u_wall - (mean fluid velocity around them): u = 0 on the wall


class Slip(enum.Enum):
    NO_SLIP = "no-slip"
    FREE_SLIP = "free-slip"


class Temperature(enum.Enum):
    REPORT = "report"  # T = sqrt(sum (u - U_bar)^2), report eq. (20)-(21)
    KINETIC = "kinetic"  # T = (1/D_s) sum (u - U_bar)^2
    EQUILIBRIUM = "equilibrium"  # T = d_m^2 |gamma_dot|^2 / (15 (1 - e))


class ShearRate(enum.Enum):
    """The shear rate ``|gamma_dot|`` of ``[frictional_stress]``."""

    MPS = "mps"  # the MPS velocity gradient, normalised by D_s/n0 (exact on a lattice)
    CORRECTED = "corrected"  # times the inverse moment matrix (exact for a linear flow on any arrangement)


class ViscousLaplacian(enum.Enum):
    """The Laplacian of the implicit viscous step of ``[frictional_stress]``."""

    MPS = "mps"  # the standard MPS Laplacian (exact for quadratic fields on a lattice)
    CORRECTED = "corrected"  # pair weights corrected by the fourth moments (exact on any arrangement)


class FrictionModel(enum.Enum):
    """The frictional (quasi-static) stress ``tau = mu p`` of ``[frictional_stress]``."""

    MU_I = "mu-i"  # mu(I) of GDR MiDi (2004) / Jop, Forterre & Pouliquen (2006)
    TAKAHASHI_TSUJIMOTO_1997 = "takahashi-tsujimoto-1997"  # skeleton pressure share times tan(phi)


class Concentration(enum.Enum):
    FIXED = "fixed"  # mode B: one C per scene (report 2.2.3)


# --- semi-implicit mode A (keys documented in docs/semi-implicit.md) ------------------
class Phase(enum.Enum):
    LIQUID = "liquid"  # particles of kind fluid
    SOLID = "solid"  # particles of kind solid (mode A two-phase, report 2.1)


class PpeLaplacian(enum.Enum):
    """Variable-density HL Laplacian of the PPE."""

    MEAN_DENSITY = "mean-density"  # c re/|r_ij|^3 * 2/(rho_i + rho_j): symmetric
    REPORT = "report"  # eq. (9) as printed, (4/rho_j - 1/rho_i) in 2D: non-symmetric


class PressureSolver(enum.Enum):
    AUTO = "auto"  # cg-amg for a symmetric matrix (mean-density), else bicgstab-amg
    BICGSTAB_ILU = "bicgstab-ilu"  # the report's method (scipy spilu + bicgstab)
    BICGSTAB_AMG = "bicgstab-amg"  # bicgstab preconditioned by pyamg smoothed aggregation
    CG_AMG = "cg-amg"  # conjugate gradient + AMG; only for a symmetric matrix
    CG = "cg"  # plain conjugate gradient with Jacobi; only for a symmetric matrix


class DragLaw(enum.Enum):
    SCHILLER_NAUMANN = "schiller-naumann"  # C_D = 24/Re (1 + 0.15 Re^0.687), 0.44 above Re 1000
    NONE = "none"
# --- end semi-implicit enums -----------------------------------------------------------


OUTPUT_FIELDS = (
    "p",
    "n",
    "kind",
    "free_surface",
    "concentration",
    "granular_temperature",
    "viscosity_effective",
    "held",
)
DEFAULT_OUTPUT_FIELDS = ("p", "n", "kind")


# ----------------------------------------------------------------------------- objects
@dataclass(frozen=True)
class SceneInfo:
    name: str
    description: str
    reproduces: str = ""
    source: str = ""
    assumptions: str = ""
    expected_runtime: str = ""


PERIODIC_AXES = {2: ("x",), 3: ("x", "y")}


@dataclass(frozen=True)
class Domain:
    """Axis-aligned bounds in m; particles leaving them are removed and counted, except
    along a ``periodic`` axis, where they re-enter at the other side."""

    min_m: tuple[float, ...]
    max_m: tuple[float, ...]
    periodic: tuple[str, ...] = ()

    def period_m(self) -> np.ndarray:
        """Period per axis (3 components, m; 0 on non-periodic axes)."""
        period = np.zeros(3)
        for name in self.periodic:
            axis = "xyz".index(name)
            period[axis] = self.max_m[axis] - self.min_m[axis]
        return period

    def origin_m(self) -> np.ndarray:
        origin = np.zeros(3)
        origin[: len(self.min_m)] = self.min_m
        return origin


@dataclass(frozen=True)
class Numerics:
    d0_m: float
    re_over_d0: float
    end_time_s: float
    sound_speed_m_per_s: float = 22.0
    courant: float = 0.2
    beta: float = 0.97
    viscous_number: float = 0.125
    acceleration_number: float = 0.25
    dt_max_s: float = 1.0e-3
    max_steps: int = 0  # 0 = no limit
    neighbour_skin_over_d0: float = 0.25
    idle_walls: bool = True  # mode B: walls beyond the list radius of every flow particle are not computed
    relaxation_time_s: float = 0.0  # damped settling of the start lattice before t = 0 (solver/run.py)
    relaxation_damping_time_s: float = 0.02  # e-folding time of the velocity damping while relaxing
    perturbation_over_d0: float = 0.0  # start positions of flow particles displaced by up to this x d0 (solver/geometry.py)
    perturbation_seed: int = 0

    @property
    def re_m(self) -> float:
        return self.re_over_d0 * self.d0_m


@dataclass(frozen=True)
class Scheme:
    """Resolved options of the explicit scheme (every field concrete)."""

    variant: Variant
    density: DensityModel
    density_diffusion: float
    gradient: GradientModel
    laplacian: LaplacianModel
    shifting: float
    collision_distance_over_d0: float
    collision_wall_distance_over_d0: float
    collision_restitution: float
    wall_pressure: WallPressure
    initial_pressure: InitialPressure = InitialPressure.ZERO
    wall_velocity: WallVelocity = WallVelocity.ZERO
    shift_velocity_correction: bool = False
    eos_clip_negative: bool = True


SCHEME_PRESETS: Mapping[Variant, Mapping[str, Any]] = {
    Variant.REPORT: dict(
        density=DensityModel.GEOMETRIC,
        density_diffusion=0.0,
        gradient=GradientModel.STANDARD,
        laplacian=LaplacianModel.HIGHER_ORDER,
        shifting=0.0,
        # the plain scheme carries a collision model at 0.5 d0: without it a particle is
        # thrown out at the far-wall impact of the dam break
        collision_distance_over_d0=0.5,
        collision_wall_distance_over_d0=0.5,
        collision_restitution=0.2,
        wall_pressure=WallPressure.EOS,
        initial_pressure=InitialPressure.ZERO,
        wall_velocity=WallVelocity.ZERO,
        shift_velocity_correction=False,
    ),
    Variant.STABILISED: dict(
        density=DensityModel.CONTINUITY,
        density_diffusion=0.35,
        gradient=GradientModel.SYMMETRIC,
        # the standard Laplacian (15) is exact on the lattice like the normalised HL one,
        # and stays close to the exact value on the sheared arrangement of a film flow,
        # where the r^-3 weights of HL amplify small irregularities (docs/scenes.md)
        laplacian=LaplacianModel.STANDARD,
        # particle shifting is available (0.01 is a usual strength) but off: it lowers the
        # accuracy of film flows, inflows and the dam-break front (docs/scenes.md)
        shifting=0.0,
        collision_distance_over_d0=0.5,
        # fluid-wall pairs collide from 0.8 d0, so that a fast impact cannot pass through
        # a gap of the wall lattice (0.71 d0 from its four wall particles in 3D)
        collision_wall_distance_over_d0=0.8,
        collision_restitution=0.2,
        # wall particles evolve their number density like the fluid and take the
        # equation of state, so a wall pushes back on fluid that approaches it; the
        # extrapolated (Adami) wall pressure does not, and lets fast 3D impacts through
        # the gaps of the wall lattice
        wall_pressure=WallPressure.EOS,
        initial_pressure=InitialPressure.HYDROSTATIC,
        # a no-slip wall at rest in the viscous term under-resists the shear next to it,
        # so a film slides at the bed; mirrored velocities put u = 0 on the wall
        wall_velocity=WallVelocity.MIRRORED,
        # the Taylor step u + (dr . grad) u for a shifted particle is an option, off: it
        # hardly reduces the error shifting causes on a film and enlarges it on the dam
        # break (docs/scenes.md)
        shift_velocity_correction=False,
    ),
}


@dataclass(frozen=True)
class Gravity:
    magnitude_m_per_s2: float = 9.81
    slope_deg: float = 0.0

    def vector(self, dimension: int) -> tuple[float, float, float]:
        """Gravity in flume-aligned axes, always 3 components (the last axis of the
        dimension is bed-normal): 2D ``(g sin, -g cos, 0)``, 3D ``(g sin, 0, -g cos)``."""
        s = math.sin(math.radians(self.slope_deg)) * self.magnitude_m_per_s2
        c = math.cos(math.radians(self.slope_deg)) * self.magnitude_m_per_s2
        return (s, -c, 0.0) if dimension == 2 else (s, 0.0, -c)


@dataclass(frozen=True)
class Material:
    name: str
    density_kg_per_m3: float
    kinematic_viscosity_m2_per_s: float
    phase: "Phase" = Phase.LIQUID  # semi-implicit two-phase


@dataclass(frozen=True)
class CollisionalStress:
    """Kinetic-theory collisional stress, report eq. (19)-(21)."""

    alpha: float = 1.0
    concentration: float = 0.4
    max_concentration: float = 0.55
    grain_diameter_m: float = 3.0e-3
    restitution: float = 0.85
    grain_density_kg_per_m3: float = 2650.0
    temperature: Temperature = Temperature.REPORT


@dataclass(frozen=True)
class FrictionalStress:
    """Frictional (quasi-static) shear stress ``tau = mu_eff p_eff`` as a viscosity
    ``nu_f = mu_eff p_eff / (rho sqrt(gamma_dot^2 + lambda^2))``, at most
    ``max_viscosity_m2_per_s`` (docs/friction.md).

    ``mu-i``: ``mu_eff = mu_s + (mu_2 - mu_s) / (I0 / I + 1)`` with the inertial number
    ``I = gamma_dot d / sqrt(p / rho_grain)``, ``p_eff = p``.
    ``takahashi-tsujimoto-1997``: ``mu_eff = tan(phi)``, ``p_eff = p ((C - C3)/(C* - C3))^(1/5)``
    for ``C > C3`` (the skeleton's share of the pressure), 0 below.
    ``p`` is the effective pressure, the particle pressure less the pore fluid's hydrostatic
    pressure (``pore_fluid_density_kg_per_m3``: by default the liquid's in mode A, 0 in
    mode B, where the mixture's particle pressure is then used whole).
    """

    model: FrictionModel = FrictionModel.MU_I
    mu_s: float = 0.382  # tan(20.9 deg): glass beads (Jop, Forterre & Pouliquen 2006)
    mu_2: float = 0.644  # tan(32.76 deg)
    i0: float = 0.279
    grain_diameter_m: float = 0.5e-3
    grain_density_kg_per_m3: float = 2500.0
    friction_angle_deg: float = 35.0  # phi of the skeleton stress
    threshold_concentration: float = 0.5  # C3: below it the skeleton carries no load
    max_concentration: float = 0.6  # C*
    concentration: float = 0.55  # C of the explicit mode's mixture (one value per scene)
    regularisation_shear_rate_per_s: float = 1.0e-3  # lambda: the static limit's rate
    max_viscosity_m2_per_s: float = 100.0
    # the density of the fluid in the skeleton's pores (mode A's solid phase, mode B's
    # mixture), whose hydrostatic pressure is taken off the particle pressure; 0: dry
    pore_fluid_density_kg_per_m3: float = 0.0
    #: the velocity gradient the shear rate comes from (docs/friction.md)
    shear_rate: ShearRate = ShearRate.MPS
    #: the Laplacian of the implicit viscous step (docs/friction.md)
    laplacian: ViscousLaplacian = ViscousLaplacian.MPS

    def friction_coefficient_static(self) -> float:
        """The friction of the material at rest: ``mu_s`` or ``tan(phi)``."""
        if self.model is FrictionModel.MU_I:
            return self.mu_s
        return math.tan(math.radians(self.friction_angle_deg))


@dataclass(frozen=True)
class SemiImplicit:
    """Options of the semi-implicit projection step (mode A, report 2.1;
    docs/semi-implicit.md)."""

    laplacian: PpeLaplacian = PpeLaplacian.MEAN_DENSITY
    hl_coefficient: float = 2.0  # c of the PPE HL Laplacian: 2 pairs with the HS source; 3 = eq. (6)
    solver: PressureSolver = PressureSolver.AUTO
    rtol: float = 1.0e-8
    max_iterations: int = 500
    preconditioner_reuse_steps: int = 10
    gradient: GradientModel = GradientModel.SYMMETRIC
    clip_negative_pressure: bool = True
    density_relaxation: float = 0.0
    drag: DragLaw = DragLaw.SCHILLER_NAUMANN
    source_hs: bool = True  # HS source (5); false with density_relaxation = 1: Koshizuka & Oka 1996
    wall_hydrostatic: bool = False  # wall rows: hydrostatic Neumann source instead of HS
    gradient_difference: bool = False  # corrector (p_j - p_i) form instead of `gradient`
    surface_ghost: float = 0.0  # p = 0 ghosts for the neighbourhood deficit (0: the report's plain Dirichlet)
    # pair collisions after the corrector (the explicit scheme's model, mass-weighted, with a
    # look-ahead of one step): 0 = off (the report's scheme)
    collision_distance_over_d0: float = 0.5
    collision_wall_distance_over_d0: float = 0.5
    collision_restitution: float = 0.2


@dataclass(frozen=True)
class Physics:
    gravity: bool = True
    viscosity: bool = True
    collisional_stress: bool = False
    frictional_stress: bool = False


@dataclass(frozen=True)
class MovableBedParameters:
    """Grain-scale Coulomb entrainment of a movable bed (docs/flumes.md, "Movable beds").

    The bed's particles are held at rest (they take part in the number density, the
    pressure and the viscous term like the flow, but do not move) until the bed-parallel
    stress the flow exerts on one of them, with its submerged weight's downslope part,
    exceeds the Coulomb resistance of its submerged weight:
    ``|rho' g_par d0 + rho a_par d0| > tan(phi) rho' g_n d0 + cohesion``, with
    ``rho' = rho - pore_fluid_density`` and ``a`` the viscous/collisional acceleration
    the flow's neighbours give it. A released particle stays mobile (solver/bed.py). A
    bed with ``erodible = false`` is a fixed bed of the same material: held for good. With
    ``redeposit_speed > 0`` a released particle of the bed that is slower than it and that
    the criterion would hold comes to rest and is held again (static friction re-engages).
    With ``sliding_friction`` a released particle keeps that Coulomb resistance as a
    friction against its bed-parallel motion, in proportion to the granular share of its
    neighbourhood in mode A (``C_i / C*``), in full in mode B."""

    friction_angle_deg: float = 35.0
    cohesion_pa: float = 0.0
    pore_fluid_density_kg_per_m3: float = 1000.0
    erodible: bool = True  # false: a fixed bed of the same material, held for good
    redeposit_speed_m_per_s: float = 0.0  # a released grain slower than this that the criterion holds is held again (0: never)
    sliding_friction: bool = False  # released grains keep the Coulomb friction of the criterion (solver/bed.py)


@dataclass(frozen=True)
class FluidBlock:
    min_m: tuple[float, ...]
    max_m: tuple[float, ...]
    material: str
    velocity_m_per_s: tuple[float, ...] = ()
    bed: MovableBedParameters | None = None  # a movable bed (type = "movable_bed"): held until entrained


@dataclass(frozen=True)
class Inflow:
    """Inflow boundary (report 2.2.3): layers of inflow particles fill
    ``[min, max]`` and move along +x at ``velocity_m_per_s``; a particle passing
    ``x = max[0]`` (the threshold) turns into fluid and a new layer enters upstream.
    ``discharge`` is the volume flux it delivers: m^3/s in 3D, m^2/s (per unit width)
    in 2D; the velocity is the discharge over the discretised cross-section."""

    min_m: tuple[float, ...]
    max_m: tuple[float, ...]
    material: str
    velocity_m_per_s: float
    discharge: float
    requested: str  # the key the scene gave: velocity, discharge or discharge_l_per_min

    @property
    def threshold_m(self) -> float:
        return self.max_m[0]


@dataclass(frozen=True)
class Box:
    """A tank: its inner volume is [min, max]; layers of wall then dummy particles are
    built outside it (``open_top`` leaves the top face open)."""

    min_m: tuple[float, ...]
    max_m: tuple[float, ...]
    wall_layers: int = 2
    dummy_layers: int = 1
    open_top: bool = True
    slip: Mapping[str, Slip] = field(default_factory=dict)  # face -> Slip
    open_faces: tuple[str, ...] = ()  # faces left out besides the top (e.g. an open downstream end)


class ProbeKind(enum.Enum):
    PRESSURE = "pressure"  # mean pressure of the wall particles of a sensor area, Pa
    WATER_LEVEL = "water_level"  # depth of the fluid column at a station above a datum, m
    FORCE = "force"  # pressure force on a wall segment along a direction, N (N/m in 2D)


@dataclass(frozen=True)
class ProbeSpec:
    """A probe sampled at its own rate while a run goes (``[[probes]]``, solver/probes.py).

    - ``pressure``: the wall particles within ``radius_m`` of ``position_m`` (the sensor's
      centre on the wall face) nearest to it (one lattice layer, within d0/2 of the
      nearest), their mean pressure;
    - ``water_level``: the fluid column within ``radius_m`` (horizontally) of the station
      ``position_m`` (its horizontal coordinates); the depth from ``datum_m`` up to the
      surface of the column's part that is connected to the bottom;
    - ``force``: the face layer (nearest the fluid along ``normal``) of the wall particles
      in ``[min_m, max_m]``, the sum of their pressure times ``d0^(D-1)``: the force along
      ``normal`` (unit, from the fluid into the wall).
    """

    name: str
    kind: ProbeKind
    rate_hz: float
    position_m: tuple[float, ...] = ()
    radius_m: float = 0.0
    datum_m: float = 0.0
    min_m: tuple[float, ...] = ()
    max_m: tuple[float, ...] = ()
    normal: tuple[float, ...] = ()


@dataclass(frozen=True)
class Gate:
    """A wall block moved by a prescribed law (``type = "gate"``): wall particles on the
    d0 lattice filling ``[min, max]`` at t = 0, displaced along the unit ``direction`` by
    ``s(t)``: ``speed (t - start_time)`` between 0 and ``travel`` (constant speed), or the
    position-time table ``(times_s, positions_m)`` interpolated linearly, relative to its
    first position (before the table's first time 0, after its last the last). The wall
    particles move with the gate's velocity; the solver never moves them otherwise. A
    ``wall_block`` body is a gate that never moves (speed 0, no table): a fixed obstacle."""

    min_m: tuple[float, ...]
    max_m: tuple[float, ...]
    direction: tuple[float, ...]
    speed_m_per_s: float = 0.0
    start_time_s: float = 0.0
    travel_m: float = math.inf
    times_s: tuple[float, ...] = ()
    positions_m: tuple[float, ...] = ()
    slip: Slip = Slip.NO_SLIP
    table_source: str = ""  # where the table was read (a CSV file), for the provenance

    def travel_at(self, time_s: float) -> float:
        """``s(t)``, m along ``direction``."""
        if self.times_s:
            return float(np.interp(time_s, self.times_s, self.positions_m) - self.positions_m[0])
        return float(min(max(self.speed_m_per_s * (time_s - self.start_time_s), 0.0), self.travel_m))

    @property
    def max_speed_m_per_s(self) -> float:
        if self.times_s:
            steps = np.diff(self.positions_m) / np.diff(self.times_s)
            return float(np.abs(steps).max(initial=0.0))
        return abs(self.speed_m_per_s)


@dataclass(frozen=True)
class Outputs:
    interval_s: float
    fields: tuple[str, ...] = DEFAULT_OUTPUT_FIELDS


@dataclass(frozen=True)
class Scene:
    info: SceneInfo
    mode: Mode
    dimension: int
    domain: Domain
    numerics: Numerics
    scheme: Scheme
    gravity: Gravity
    materials: Mapping[str, Material]
    physics: Physics
    collisional_stress: CollisionalStress | None
    fluid_blocks: tuple[FluidBlock, ...]
    boxes: tuple[Box, ...]
    outputs: Outputs
    inflows: tuple[Inflow, ...] = ()
    source_toml: str = ""
    overrides: tuple[str, ...] = ()
    semi_implicit: SemiImplicit = field(default_factory=SemiImplicit)  # mode A
    frictional_stress: FrictionalStress | None = None
    probes: tuple[ProbeSpec, ...] = ()
    gates: tuple[Gate, ...] = ()

    def resolved_options(self) -> dict[str, Any]:
        """Every option as plain JSON-able values (enums by value)."""
        return _plain(self, skip={"source_toml"})


def _plain(obj: Any, skip: set[str] = frozenset()) -> Any:
    if isinstance(obj, enum.Enum):
        return obj.value
    if hasattr(obj, "__dataclass_fields__"):
        return {f.name: _plain(getattr(obj, f.name)) for f in fields(obj) if f.name not in skip}
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (tuple, list)):
        return [_plain(v) for v in obj]
    return obj


# ----------------------------------------------------------------------------- limits
#: the largest material density a scene may give (kg/m^3): above any solid (osmium,
#: 2.26e4) and low enough that pressures stay within the output's float32
MAX_DENSITY_KG_PER_M3 = 1.0e5

#: the largest gravity a scene may give (m/s^2): 1000 g, beyond geotechnical centrifuges
MAX_GRAVITY_M_PER_S2 = 1.0e4

#: magnitudes a number of a scene may have (SI units): no quantity of a flume is outside
#: them, and numbers beyond overflow or underflow the solver's arithmetic
MAGNITUDE_RANGE = (1e-30, 1e30)


def with_numerics(scene: Scene, **changes: Any) -> Scene:
    """A copy of ``scene`` with some numerics replaced (for tests and sweeps)."""
    return replace(scene, numerics=replace(scene.numerics, **changes))
