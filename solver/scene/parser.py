"""Scene TOML -> the frozen dataclasses of ``solver.scene.schema``, and overrides.

Validation happens here, once: an unknown key, a wrong type, a value out of range,
overlapping bodies or an empty fluid raise :class:`SceneError` naming the key, the value
and what is allowed. Option strings become enums here and nowhere else. Each TOML table
has its own ``_parse_*`` function; the tables are read in a fixed order, so that a scene
with several errors always reports the same one.

Overrides (``workbench run --set KEY=VALUE``) are applied to the raw TOML tables before
validation, so an override is checked exactly like the file.
"""
from __future__ import annotations

import copy
from dataclasses import replace
import tomllib
from pathlib import Path
from typing import Any, Mapping, Sequence

from solver.scene.checks import check_geometry
from solver.scene.lattice import cross_section_points
from solver.scene.schema import (
    DEFAULT_OUTPUT_FIELDS, MAX_DENSITY_KG_PER_M3, MAX_GRAVITY_M_PER_S2, OUTPUT_FIELDS, PERIODIC_AXES,
    SCHEME_PRESETS, Box, CollisionalStress, DensityModel, FrictionalStress, FrictionModel, Domain, DragLaw, FluidBlock, GradientModel, Gravity,
    Inflow, InitialPressure, LaplacianModel, Material, Mode, MovableBedParameters, Numerics, Outputs, Phase,
    Gate, Physics, PpeLaplacian, PressureSolver, Scene, SceneError, SceneInfo, Scheme, SemiImplicit, ShearRate, Slip,
    Temperature, Variant, ViscousLaplacian, WallPressure, WallVelocity,
)
from solver.scene.gate import parse_gate, parse_wall_block
from solver.scene.probes import parse_probes
from solver.scene.tables import Table, bounds

_FACES_2D = ("bottom", "top", "x_min", "x_max")
_FACES_3D = ("bottom", "top", "x_min", "x_max", "y_min", "y_max")


def _parse_scene(raw: Mapping[str, Any], source: str, overrides: Sequence[str], base_dir: Path | None = None) -> Scene:
    """Reads the tables in a fixed order, then checks the scene as a whole (``checks``)."""
    top = Table(raw, "")
    info, mode, dim = _parse_info(top)
    domain = _parse_domain(top, dim)
    numerics = _parse_numerics(top, dim)
    scheme = _parse_scheme(top)
    gravity = _parse_gravity(top)
    materials = _parse_materials(top)
    physics = _parse_physics(top)
    stress = _parse_collisional_stress(top, physics, mode)
    friction = _parse_frictional_stress(top, physics, mode, materials, stress)
    semi = _parse_semi_implicit(top, mode)
    blocks, boxes, inflows, gates = _parse_bodies(raw, top, dim, numerics.d0_m, materials, base_dir)
    outputs = _parse_outputs(top)
    probes = parse_probes(raw, top, dim, numerics.d0_m, domain, outputs)
    top.finish()

    scene = Scene(
        info=info,
        mode=mode,
        dimension=dim,
        domain=domain,
        numerics=numerics,
        scheme=scheme,
        gravity=gravity,
        materials=materials,
        physics=physics,
        collisional_stress=stress,
        fluid_blocks=tuple(blocks),
        boxes=tuple(boxes),
        outputs=outputs,
        inflows=tuple(inflows),
        source_toml=source,
        overrides=tuple(overrides),
        semi_implicit=semi,
        frictional_stress=friction,
        probes=probes,
        gates=tuple(gates),
    )
    check_geometry(scene)
    return scene


def _parse_info(top: Table) -> tuple[SceneInfo, Mode, int]:
    """``[scene]``: the description, the mode and the dimension."""
    info_t = top.table("scene", required=True)
    info = SceneInfo(
        name=info_t.get("name", str),
        description=info_t.get("description", str),
        reproduces=info_t.get("reproduces", str, ""),
        source=info_t.get("source", str, ""),
        assumptions=info_t.get("assumptions", str, ""),
        expected_runtime=info_t.get("expected_runtime", str, ""),
    )
    mode = info_t.choice("mode", Mode, Mode.EXPLICIT)
    dim = info_t.get("dimension", int)
    if dim not in (2, 3):
        raise SceneError(f"'scene.dimension' = {dim!r} is not allowed; allowed: 2, 3")
    info_t.finish()
    return info, mode, dim


def _parse_domain(top: Table, dim: int) -> Domain:
    dom_t = top.table("domain", required=True)
    periodic = dom_t.get("periodic", list, [])
    allowed_axes = PERIODIC_AXES[dim]
    for name in periodic:
        if not isinstance(name, str) or name not in allowed_axes:
            raise SceneError(
                f"'domain.periodic' has {name!r}; allowed in {dim}D: {', '.join(map(repr, allowed_axes))} "
                "(the bed-normal axis cannot be periodic)")
    domain = Domain(*bounds(dom_t, dim, "domain bounds"), periodic=tuple(dict.fromkeys(periodic)))
    dom_t.finish()
    return domain


def _parse_numerics(top: Table, dim: int) -> Numerics:
    num_t = top.table("numerics", required=True)
    default_re = 2.1 if dim == 2 else 2.4
    numerics = Numerics(
        d0_m=num_t.get("d0", float, exclusive_min=0.0),
        re_over_d0=num_t.get("re_over_d0", float, default_re, minimum=1.5, maximum=4.5),
        end_time_s=num_t.get("end_time", float, exclusive_min=0.0),
        sound_speed_m_per_s=num_t.get("sound_speed", float, 22.0, exclusive_min=0.0),
        courant=num_t.get("courant", float, 0.2, exclusive_min=0.0, maximum=1.0),
        beta=num_t.get("beta", float, 0.97, exclusive_min=0.0, exclusive_max=1.0),
        viscous_number=num_t.get("viscous_number", float, 0.125, exclusive_min=0.0, maximum=0.5),
        acceleration_number=num_t.get("acceleration_number", float, 0.25, exclusive_min=0.0, maximum=1.0),
        dt_max_s=num_t.get("dt_max", float, 1.0e-3, exclusive_min=0.0),
        max_steps=num_t.get("max_steps", int, 0, minimum=0),
        neighbour_skin_over_d0=num_t.get("neighbour_skin_over_d0", float, 0.25, minimum=0.0, maximum=1.0),
        idle_walls=num_t.get("idle_walls", bool, True),
        relaxation_time_s=num_t.get("relaxation_time", float, 0.0, minimum=0.0),
        relaxation_damping_time_s=num_t.get("relaxation_damping_time", float, 0.02, exclusive_min=0.0),
        perturbation_over_d0=num_t.get("perturbation_over_d0", float, 0.0, minimum=0.0, maximum=0.01),
        perturbation_seed=num_t.get("perturbation_seed", int, 0, minimum=0),
    )
    num_t.finish()
    return numerics


def _parse_scheme(top: Table) -> Scheme:
    """``[scheme]``: the variant's preset, with any option given overriding it."""
    sch_t = top.table("scheme")
    variant = sch_t.choice("variant", Variant, Variant.STABILISED)
    preset = SCHEME_PRESETS[variant]
    scheme = Scheme(
        variant=variant,
        density=sch_t.choice("density", DensityModel, preset["density"]),
        density_diffusion=sch_t.get("density_diffusion", float, preset["density_diffusion"], minimum=0.0, maximum=2.0),
        gradient=sch_t.choice("gradient", GradientModel, preset["gradient"]),
        laplacian=sch_t.choice("laplacian", LaplacianModel, preset["laplacian"]),
        shifting=sch_t.get("shifting", float, preset["shifting"], minimum=0.0, maximum=0.2),
        collision_distance_over_d0=sch_t.get(
            "collision_distance_over_d0", float, preset["collision_distance_over_d0"], minimum=0.0, maximum=1.0
        ),
        collision_wall_distance_over_d0=sch_t.get(
            "collision_wall_distance_over_d0", float, preset["collision_wall_distance_over_d0"], minimum=0.0, maximum=1.0
        ),
        collision_restitution=sch_t.get("collision_restitution", float, preset["collision_restitution"], minimum=0.0, maximum=1.0),
        wall_pressure=sch_t.choice("wall_pressure", WallPressure, preset["wall_pressure"]),
        initial_pressure=sch_t.choice("initial_pressure", InitialPressure, preset["initial_pressure"]),
        wall_velocity=sch_t.choice("wall_velocity", WallVelocity, preset["wall_velocity"]),
        shift_velocity_correction=sch_t.get("shift_velocity_correction", bool, preset["shift_velocity_correction"]),
    )
    if scheme.initial_pressure is InitialPressure.HYDROSTATIC and scheme.density is not DensityModel.CONTINUITY:
        raise SceneError(
            f"'scheme.initial_pressure' = 'hydrostatic' needs 'scheme.density' = 'continuity' (got "
            f"{scheme.density.value!r}): a geometric number density cannot hold a prescribed pressure; "
            "allowed with 'geometric': 'zero'"
        )
    sch_t.finish()
    return scheme


def _parse_gravity(top: Table) -> Gravity:
    g_t = top.table("gravity")
    gravity = Gravity(
        magnitude_m_per_s2=g_t.get("magnitude", float, 9.81, minimum=0.0, maximum=MAX_GRAVITY_M_PER_S2),
        slope_deg=g_t.get("slope_deg", float, 0.0, minimum=-90.0, maximum=90.0),
    )
    g_t.finish()
    return gravity


def _parse_materials(top: Table) -> dict[str, Material]:
    mats_t = top.table("materials", required=True)
    materials: dict[str, Material] = {}
    for name in list(mats_t.data):
        m_t = mats_t.table(name)
        materials[name] = Material(
            name=name,
            density_kg_per_m3=m_t.get("density", float, exclusive_min=0.0, maximum=MAX_DENSITY_KG_PER_M3),
            kinematic_viscosity_m2_per_s=m_t.get("kinematic_viscosity", float, 1.0e-6, minimum=0.0),
            phase=m_t.choice("phase", Phase, Phase.LIQUID),  # semi-implicit two-phase
        )
        m_t.finish()
    if not materials:
        raise SceneError("[materials] is empty: define at least one material, e.g. [materials.water]")
    return materials


def _parse_physics(top: Table) -> Physics:
    ph_t = top.table("physics")
    physics = Physics(
        gravity=ph_t.get("gravity", bool, True),
        viscosity=ph_t.get("viscosity", bool, True),
        collisional_stress=ph_t.get("collisional_stress", bool, False),
        frictional_stress=ph_t.get("frictional_stress", bool, False),
    )
    ph_t.finish()
    return physics


def _parse_collisional_stress(top: Table, physics: Physics, mode: Mode) -> CollisionalStress | None:
    """``[collisional_stress]``, read when the stress is on or the table is given."""
    cs_t = top.table("collisional_stress")
    stress = None
    if physics.collisional_stress or cs_t.data:
        stress = CollisionalStress(
            alpha=cs_t.get("alpha", float, 1.0, minimum=0.0),
            concentration=cs_t.get("concentration", float, 0.4, exclusive_min=0.0, exclusive_max=1.0),
            max_concentration=cs_t.get("max_concentration", float, 0.55, exclusive_min=0.0, exclusive_max=1.0),
            grain_diameter_m=cs_t.get("grain_diameter", float, 3.0e-3, exclusive_min=0.0),
            restitution=cs_t.get("restitution", float, 0.85, minimum=0.0, exclusive_max=1.0),
            grain_density_kg_per_m3=cs_t.get("grain_density", float, 2650.0, exclusive_min=0.0),
            temperature=cs_t.choice("temperature", Temperature, Temperature.REPORT),
        )
        if stress.concentration >= stress.max_concentration and mode is not Mode.SEMI_IMPLICIT:
            # (mode A computes C_i per particle and does not use the fixed concentration)
            raise SceneError(
                f"'collisional_stress.concentration' = {stress.concentration!r} must be below "
                f"'collisional_stress.max_concentration' = {stress.max_concentration!r}: the radial "
                "distribution function g0 = (1 - (C/C*)^(1/3))^-1 diverges at C = C*"
            )
    cs_t.finish()
    return stress


def _parse_frictional_stress(top: Table, physics: Physics, mode: Mode, materials: Mapping[str, Material],
                             stress: CollisionalStress | None = None) -> FrictionalStress | None:
    """``[frictional_stress]``, read when the term is on or the table is given; refused
    when its parameters contradict one another or no material can carry it. With the
    collisional stress on too, the mixture's concentration (mode B) and ``C*`` are the
    collisional stress's: given again, they must be the same. In mode A ``C*`` is always
    ``collisional_stress.max_concentration``, which scales the solid phase's concentration
    ``C_i`` (a packed region has ``C = C*``)."""
    fs_t = top.table("frictional_stress")
    friction = None
    if physics.frictional_stress or fs_t.data:
        d = FrictionalStress()  # the defaults
        shared = {}
        if mode is Mode.SEMI_IMPLICIT:
            shared["max_concentration"] = (stress or CollisionalStress()).max_concentration
        elif stress is not None and physics.collisional_stress:
            shared = {"max_concentration": stress.max_concentration, "concentration": stress.concentration}
        for key, value in shared.items():
            given = fs_t.data.get(key)
            if given is not None and isinstance(given, (int, float)) and abs(float(given) - value) > 1e-12:
                why = ("it scales the solid phase's concentration C_i" if mode is Mode.SEMI_IMPLICIT
                       else "both terms describe the same mixture")
                raise SceneError(
                    f"'frictional_stress.{key}' = {given!r} differs from 'collisional_stress.{key}' = {value!r}: "
                    f"{why}; give it once (in [collisional_stress]) or the same")
        d = replace(d, **shared)
        friction = FrictionalStress(
            model=fs_t.choice("model", FrictionModel, d.model),
            mu_s=fs_t.get("mu_s", float, d.mu_s, exclusive_min=0.0),
            mu_2=fs_t.get("mu_2", float, d.mu_2, exclusive_min=0.0),
            i0=fs_t.get("i0", float, d.i0, exclusive_min=0.0),
            grain_diameter_m=fs_t.get("grain_diameter", float, d.grain_diameter_m, exclusive_min=0.0),
            grain_density_kg_per_m3=fs_t.get("grain_density", float, d.grain_density_kg_per_m3, exclusive_min=0.0),
            friction_angle_deg=fs_t.get("friction_angle_deg", float, d.friction_angle_deg, exclusive_min=0.0,
                                        exclusive_max=90.0),
            threshold_concentration=fs_t.get("threshold_concentration", float, d.threshold_concentration,
                                             minimum=0.0, exclusive_max=1.0),
            max_concentration=fs_t.get("max_concentration", float, d.max_concentration, exclusive_min=0.0,
                                       exclusive_max=1.0),
            concentration=fs_t.get("concentration", float, d.concentration, exclusive_min=0.0, exclusive_max=1.0),
            regularisation_shear_rate_per_s=fs_t.get("regularisation_shear_rate", float,
                                                     d.regularisation_shear_rate_per_s, exclusive_min=0.0),
            max_viscosity_m2_per_s=fs_t.get("max_viscosity", float, d.max_viscosity_m2_per_s, exclusive_min=0.0),
            pore_fluid_density_kg_per_m3=_pore_fluid_density(fs_t, mode, materials),
            shear_rate=fs_t.choice("shear_rate", ShearRate, d.shear_rate),
            laplacian=fs_t.choice("laplacian", ViscousLaplacian, d.laplacian),
        )
        _check_friction(friction, mode, materials)
    fs_t.finish()
    return friction


def _pore_fluid_density(fs_t: Table, mode: Mode, materials: Mapping[str, Material]) -> float:
    """``frictional_stress.pore_fluid_density``, kg/m3. Mode A: by default the density of the
    scene's first liquid (a saturated skeleton), 0 without one (dry). Mode B: by default 0,
    the mixture's particle pressure; given, the mixture is saturated with that pore fluid."""
    liquids = [m for m in materials.values() if m.phase is Phase.LIQUID]
    default = liquids[0].density_kg_per_m3 if liquids and mode is Mode.SEMI_IMPLICIT else 0.0
    return fs_t.get("pore_fluid_density", float, default, minimum=0.0)


def _check_friction(friction: FrictionalStress, mode: Mode, materials: Mapping[str, Material]) -> None:
    if friction.model is FrictionModel.MU_I and friction.mu_2 < friction.mu_s:
        raise SceneError(
            f"'frictional_stress.mu_2' = {friction.mu_2!r} is below 'frictional_stress.mu_s' = {friction.mu_s!r}: "
            "mu(I) rises from mu_s at rest to mu_2 at large I; allowed: mu_2 >= mu_s")
    if friction.model is FrictionModel.TAKAHASHI_TSUJIMOTO_1997:
        if friction.threshold_concentration >= friction.max_concentration:
            raise SceneError(
                f"'frictional_stress.threshold_concentration' = {friction.threshold_concentration!r} must be "
                f"below 'frictional_stress.max_concentration' = {friction.max_concentration!r}: the skeleton "
                "carries load between C3 and C*")
        if mode is Mode.EXPLICIT and friction.concentration <= friction.threshold_concentration:
            raise SceneError(
                f"'frictional_stress.concentration' = {friction.concentration!r} is not above "
                f"'frictional_stress.threshold_concentration' = {friction.threshold_concentration!r}: the "
                "mixture's skeleton would carry no load, so the term would do nothing; allowed: C3 < C <= C*")
        if mode is Mode.EXPLICIT and friction.concentration > friction.max_concentration:
            raise SceneError(
                f"'frictional_stress.concentration' = {friction.concentration!r} is above "
                f"'frictional_stress.max_concentration' = {friction.max_concentration!r}; allowed: C3 < C <= C*")
    if mode is Mode.SEMI_IMPLICIT and not any(m.phase is Phase.SOLID for m in materials.values()):
        raise SceneError(
            "'physics.frictional_stress' is on but no material has phase = 'solid': in the semi-implicit "
            "mode the frictional stress acts on the solid phase; add a solid material or turn the term off")


def _parse_semi_implicit(top: Table, mode: Mode) -> SemiImplicit:
    """``[semi_implicit]``: the options of mode A (an error in the explicit mode)."""
    si_t = top.table("semi_implicit")
    semi = SemiImplicit(
        laplacian=si_t.choice("laplacian", PpeLaplacian, PpeLaplacian.MEAN_DENSITY),
        hl_coefficient=si_t.get("hl_coefficient", float, 2.0, exclusive_min=0.0, maximum=4.0),
        solver=si_t.choice("solver", PressureSolver, PressureSolver.AUTO),
        rtol=si_t.get("rtol", float, 1.0e-8, exclusive_min=0.0, exclusive_max=1.0),
        max_iterations=si_t.get("max_iterations", int, 500, minimum=1),
        preconditioner_reuse_steps=si_t.get("preconditioner_reuse_steps", int, 10, minimum=1),
        gradient=si_t.choice("gradient", GradientModel, GradientModel.SYMMETRIC),
        clip_negative_pressure=si_t.get("clip_negative_pressure", bool, True),
        density_relaxation=si_t.get("density_relaxation", float, 0.0, minimum=0.0, maximum=1.0),
        drag=si_t.choice("drag", DragLaw, DragLaw.SCHILLER_NAUMANN),
        source_hs=si_t.get("source_hs", bool, True),
        wall_hydrostatic=si_t.get("wall_hydrostatic", bool, False),
        gradient_difference=si_t.get("gradient_difference", bool, False),
        surface_ghost=si_t.get("surface_ghost", float, 0.0, minimum=0.0, maximum=20.0),
        collision_distance_over_d0=si_t.get("collision_distance_over_d0", float, 0.5, minimum=0.0, maximum=1.0),
        collision_wall_distance_over_d0=si_t.get("collision_wall_distance_over_d0", float, 0.5, minimum=0.0,
                                                 maximum=1.0),
        collision_restitution=si_t.get("collision_restitution", float, 0.2, minimum=0.0, maximum=1.0),
    )
    if semi.solver in (PressureSolver.CG, PressureSolver.CG_AMG) and semi.laplacian is PpeLaplacian.REPORT:
        raise SceneError(
            f"'semi_implicit.solver' = {semi.solver.value!r} needs a symmetric matrix, but "
            "'semi_implicit.laplacian' = 'report' (eq. 9) is not symmetric; allowed with 'report': "
            "'bicgstab-ilu', 'bicgstab-amg'"
        )
    if si_t.data and mode is not Mode.SEMI_IMPLICIT:
        raise SceneError("[semi_implicit] is given but 'scene.mode' is not 'semi-implicit'")
    si_t.finish()
    return semi


def _parse_bodies(raw: Mapping[str, Any], top: Table, dim: int, d0: float, materials: Mapping[str, Material],
                  base_dir: Path | None = None) -> tuple[list[FluidBlock], list[Box], list[Inflow], list[Gate]]:
    """``[[bodies]]``: fluid blocks, movable beds, boxes, inflows and gates, in the file's order."""
    bodies_raw = raw.get("bodies", [])
    top.used.add("bodies")
    if not isinstance(bodies_raw, list):
        raise SceneError("'bodies' must be an array of tables ([[bodies]])")
    blocks: list[FluidBlock] = []
    boxes: list[Box] = []
    inflows: list[Inflow] = []
    gates: list[Gate] = []
    for index, body in enumerate(bodies_raw):
        b_t = Table(body, f"bodies[{index}]")
        kind = b_t.get("type", str)
        if kind in ("fluid_block", "movable_bed"):
            blocks.append(_parse_block(b_t, index, kind, dim, materials))
        elif kind == "inflow":
            inflows.append(_parse_inflow(b_t, index, dim, d0, materials))
        elif kind == "box":
            boxes.append(_parse_box(b_t, index, dim))
        elif kind == "gate":
            gates.append(parse_gate(b_t, index, dim, d0, base_dir))
        elif kind == "wall_block":
            gates.append(parse_wall_block(b_t, index, dim, d0))
        else:
            raise SceneError(
                f"'bodies[{index}].type' = {kind!r} is not allowed; allowed: 'fluid_block', 'movable_bed', 'box', "
                "'inflow', 'gate', 'wall_block'")
        b_t.finish()
    return blocks, boxes, inflows, gates




def _parse_block(b_t: Table, index: int, kind: str, dim: int, materials: Mapping[str, Material]) -> FluidBlock:
    """A body of type ``fluid_block`` or ``movable_bed`` (a fluid block at rest, held)."""
    lo, hi = bounds(b_t, dim, "fluid block" if kind == "fluid_block" else "movable bed")
    material = b_t.get("material", str)
    if material not in materials:
        raise SceneError(
            f"'bodies[{index}].material' = {material!r} is not defined; defined: {', '.join(materials)}"
        )
    if kind == "fluid_block":
        return FluidBlock(lo, hi, material, b_t.vector("velocity", dim, (0.0,) * dim))
    return FluidBlock(lo, hi, material, (0.0,) * dim, _parse_bed(b_t, index, materials[material]))


def _parse_box(b_t: Table, index: int, dim: int) -> Box:
    """A body of type ``box``: its inner volume, layers, slip per face and open faces."""
    lo, hi = bounds(b_t, dim, "box inner volume")
    faces = _FACES_2D if dim == 2 else _FACES_3D
    slip_raw = b_t.data.get("slip", "no-slip")
    b_t.used.add("slip")
    if isinstance(slip_raw, str):
        slip_raw = {face: slip_raw for face in faces}
    elif isinstance(slip_raw, dict):
        bad = sorted(set(slip_raw) - set(faces))
        if bad:
            raise SceneError(f"'bodies[{index}].slip' has unknown face {bad[0]!r}; allowed: {', '.join(faces)}")
        slip_raw = {face: slip_raw.get(face, "no-slip") for face in faces}
    else:
        raise SceneError(
            f"'bodies[{index}].slip' = {slip_raw!r} must be 'no-slip', 'free-slip' or a table per face"
        )
    slip: dict[str, Slip] = {}
    for face, value in slip_raw.items():
        try:
            slip[face] = Slip(value)
        except ValueError:
            raise SceneError(
                f"'bodies[{index}].slip.{face}' = {value!r} is not allowed; allowed: 'no-slip', 'free-slip'"
            ) from None
    return Box(
        lo,
        hi,
        wall_layers=b_t.get("wall_layers", int, 2, minimum=1, maximum=6),
        dummy_layers=b_t.get("dummy_layers", int, 1, minimum=0, maximum=6),
        open_top=b_t.get("open_top", bool, True),
        slip=slip,
        open_faces=_open_faces(b_t, index, faces),
    )


def _parse_outputs(top: Table) -> Outputs:
    out_t = top.table("outputs", required=True)
    out_fields = out_t.data.get("fields", list(DEFAULT_OUTPUT_FIELDS))
    out_t.used.add("fields")
    if not isinstance(out_fields, list) or not all(isinstance(f, str) for f in out_fields):
        raise SceneError(f"'outputs.fields' = {out_fields!r} must be a list of field names")
    for name in out_fields:
        if name not in OUTPUT_FIELDS:
            raise SceneError(f"'outputs.fields' has {name!r}; allowed: {', '.join(OUTPUT_FIELDS)}")
    outputs = Outputs(
        interval_s=out_t.get("interval", float, exclusive_min=0.0),
        fields=tuple(dict.fromkeys(out_fields)),
    )
    out_t.finish()
    return outputs


def _parse_bed(b_t: "Table", index: int, material: "Material") -> MovableBedParameters:
    bed = MovableBedParameters(
        friction_angle_deg=b_t.get("friction_angle_deg", float, 35.0, exclusive_min=0.0, exclusive_max=90.0),
        cohesion_pa=b_t.get("cohesion", float, 0.0, minimum=0.0),
        pore_fluid_density_kg_per_m3=b_t.get("pore_fluid_density", float, 1000.0, minimum=0.0),
        erodible=b_t.get("erodible", bool, True),
        redeposit_speed_m_per_s=b_t.get("redeposit_speed", float, 0.0, minimum=0.0),
        sliding_friction=b_t.get("sliding_friction", bool, False),
    )
    if bed.pore_fluid_density_kg_per_m3 >= material.density_kg_per_m3:
        raise SceneError(
            f"'bodies[{index}].pore_fluid_density' = {bed.pore_fluid_density_kg_per_m3:g} kg/m3 is not below the "
            f"bed material's density {material.density_kg_per_m3:g} kg/m3: a bed lighter than its pore fluid has "
            "no submerged weight to hold it; allowed: 0 <= pore_fluid_density < the material's density")
    return bed


def _parse_inflow(b_t: "Table", index: int, dim: int, d0: float, materials: Mapping[str, "Material"]) -> Inflow:
    lo, hi = bounds(b_t, dim, "inflow region")
    material = b_t.get("material", str)
    if material not in materials:
        raise SceneError(f"'bodies[{index}].material' = {material!r} is not defined; defined: {', '.join(materials)}")
    layers = (hi[0] - lo[0]) / d0
    if abs(layers - round(layers)) > 1e-6 or round(layers) < 2:
        raise SceneError(
            f"'bodies[{index}]' inflow region is {hi[0] - lo[0]:g} m long in x: it must hold a whole number "
            f"of at least 2 particle layers of d0 = {d0:g} m (got {layers:.6g})")
    given = [key for key in ("velocity", "discharge", "discharge_l_per_min") if key in b_t.data]
    if len(given) != 1:
        raise SceneError(
            f"'bodies[{index}]' (inflow) needs exactly one of 'velocity' (m/s), 'discharge' "
            f"({'m^3/s' if dim == 3 else 'm^2/s, per unit width'}) or 'discharge_l_per_min'; got "
            f"{', '.join(given) if given else 'none'}")
    n_cross = cross_section_points(lo, hi, d0).shape[1]
    if n_cross == 0:
        raise SceneError(f"'bodies[{index}]' inflow cross-section holds no particle at d0 = {d0:g} m")
    area = n_cross * d0 ** (dim - 1)  # m^2 (3D) or m (2D) of the discretised cross-section
    key = given[0]
    if key == "velocity":
        velocity = b_t.get("velocity", float, exclusive_min=0.0)
        discharge = velocity * area
    else:
        if key == "discharge":
            discharge = b_t.get("discharge", float, exclusive_min=0.0)
        else:
            litres = b_t.get("discharge_l_per_min", float, exclusive_min=0.0)
            discharge = litres * 1.0e-3 / 60.0
            if dim == 2:
                width = b_t.get("width", float, exclusive_min=0.0)
                discharge /= width  # unit discharge of the 2D slice
        velocity = discharge / area
    if dim == 3 or key != "discharge_l_per_min":
        if "width" in b_t.data:
            raise SceneError(
                f"'bodies[{index}].width' is only used in 2D with 'discharge_l_per_min' (the width of "
                "the flume the 2D slice stands for)")
    return Inflow(lo, hi, material, velocity, discharge, key)


def _open_faces(b_t: "Table", index: int, faces: Sequence[str]) -> tuple[str, ...]:
    raw = b_t.get("open_faces", list, [])
    for face in raw:
        if face not in faces or face == "top":
            allowed = ", ".join(repr(f) for f in faces if f != "top")
            raise SceneError(
                f"'bodies[{index}].open_faces' has {face!r}; allowed: {allowed} (the top is 'open_top')")
    return tuple(dict.fromkeys(raw))


# ----------------------------------------------------------------------------- overrides
def parse_override(text: str) -> tuple[list[str | int], Any]:
    """``numerics.d0=0.01`` -> (['numerics', 'd0'], 0.01). The value is read as a TOML value
    (numbers, booleans, strings, lists); a bare word is taken as a string. List items are
    addressed by index: ``bodies.0.max=[1, 2]``."""
    if "=" not in text:
        raise SceneError(f"override {text!r} must look like KEY=VALUE, e.g. numerics.d0=0.01")
    key, value_text = text.split("=", 1)
    key = key.strip()
    if not key:
        raise SceneError(f"override {text!r} has an empty key")
    try:
        value = tomllib.loads(f"v = {value_text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = value_text.strip()
    path: list[str | int] = [int(p) if p.isdigit() else p for p in key.split(".")]
    return path, value


def apply_overrides(raw: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    data = copy.deepcopy(raw)
    for text in overrides:
        path, value = parse_override(text)
        node: Any = data
        for depth, part in enumerate(path[:-1]):
            where = ".".join(str(p) for p in path[: depth + 1])
            if isinstance(part, int):
                if not isinstance(node, list) or part >= len(node):
                    raise SceneError(f"override {text!r}: '{where}' does not exist (no item {part})")
                node = node[part]
            else:
                if not isinstance(node, dict):
                    raise SceneError(f"override {text!r}: '{where}' is not a table")
                node = node.setdefault(part, {})
        last = path[-1]
        if isinstance(last, int):
            if not isinstance(node, list) or last >= len(node):
                raise SceneError(f"override {text!r}: item {last} does not exist")
            node[last] = value
        else:
            if not isinstance(node, dict):
                raise SceneError(f"override {text!r}: the parent of '{last}' is not a table")
            node[last] = value
    return data



# ----------------------------------------------------------------------------- text
def loads_scene(text: str, overrides: Sequence[str] = (), source: str = "", base_dir: Path | None = None) -> Scene:
    """A scene from its TOML text; ``source`` (the file) names it in a syntax error;
    ``base_dir`` (the file's folder) is where the files a scene names are looked for
    (else the current folder)."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{source or 'the scene'} is not valid TOML: {exc}") from None
    data = apply_overrides(raw, overrides)
    return _parse_scene(data, _source_text(text, overrides), overrides, base_dir)


def _source_text(text: str, overrides: Sequence[str]) -> str:
    if not overrides:
        return text
    return text + "\n# overrides applied (workbench run --set):\n" + "".join(f"# {o}\n" for o in overrides)
