"""Scenes as data: a TOML file loads into frozen, typed, validated objects.

Every key, its unit, default and allowed values are documented in ``docs/scenes.md``.
The package holds the schema (``schema``: enums, dataclasses, constants), the parser
(``parser``, reading one table at a time through ``tables``, then ``checks`` of the
scene as a whole), the lattice helpers the particle builders share (``lattice``) and the
shipped scenes (``shipped``). Everything is imported from ``solver.scene``.
"""
from solver.scene.lattice import box_faces, cross_section_points
from solver.scene.parser import apply_overrides, loads_scene, parse_override
from solver.scene.schema import (
    DEFAULT_OUTPUT_FIELDS,
    MAGNITUDE_RANGE,
    MAX_DENSITY_KG_PER_M3,
    MAX_GRAVITY_M_PER_S2,
    OUTPUT_FIELDS,
    PERIODIC_AXES,
    SCHEME_PRESETS,
    Box,
    CollisionalStress,
    Concentration,
    DensityModel,
    Domain,
    DragLaw,
    FluidBlock,
    FrictionalStress,
    FrictionModel,
    Gate,
    GradientModel,
    Gravity,
    Inflow,
    InitialPressure,
    LaplacianModel,
    Material,
    Mode,
    MovableBedParameters,
    Numerics,
    Outputs,
    Phase,
    Physics,
    PpeLaplacian,
    ProbeKind,
    ProbeSpec,
    PressureSolver,
    Scene,
    SceneError,
    SceneInfo,
    Scheme,
    SemiImplicit,
    ShearRate,
    Slip,
    Temperature,
    Variant,
    ViscousLaplacian,
    WallPressure,
    WallVelocity,
    with_numerics,
)
from solver.scene.shipped import SCENE_DIR, load_scene, resolve_scene_path, shipped_scene_names

__all__ = [
    # schema: constants
    "DEFAULT_OUTPUT_FIELDS", "MAGNITUDE_RANGE", "MAX_DENSITY_KG_PER_M3", "MAX_GRAVITY_M_PER_S2",
    "OUTPUT_FIELDS", "PERIODIC_AXES", "SCHEME_PRESETS",
    # schema: enums
    "Concentration", "DensityModel", "DragLaw", "FrictionModel", "GradientModel", "InitialPressure", "LaplacianModel", "Mode",
    "Phase", "PpeLaplacian", "PressureSolver", "ProbeKind", "ShearRate", "Slip", "Temperature", "Variant", "ViscousLaplacian", "WallPressure", "WallVelocity",
    # schema: dataclasses
    "Box", "CollisionalStress", "Domain", "FluidBlock", "FrictionalStress", "Gate", "Gravity", "Inflow", "Material", "MovableBedParameters",
    "Numerics", "Outputs", "Physics", "ProbeSpec", "Scene", "SceneError", "SceneInfo", "Scheme", "SemiImplicit",
    "with_numerics",
    # lattice helpers (solver.geometry, solver.inflow)
    "box_faces", "cross_section_points",
    # parsing and overrides
    "apply_overrides", "loads_scene", "parse_override",
    # shipped scenes
    "SCENE_DIR", "load_scene", "resolve_scene_path", "shipped_scene_names",
]
