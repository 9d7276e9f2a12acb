"""A run gives the same values whether its kernels were compiled in the process or loaded
from Numba's on-disk cache, and the kernels' cache follows every kernel source.

Evidence: self-consistency (bit-for-bit equality of two processes). With fastmath's
'reassoc' a parallel kernel compiled in the process and the same kernel loaded from the
cache summed differently: a hydrostatic tank's largest velocity component after 6 s was
0.026 m/s in the one and 0.0028 m/s in the other (docs/solver.md, "Facts behind the code")."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

# 0.3 s of the explicit tank (2D, 1,118 particles), 5 steps of the 3D collapse with the
# collisional stress (a serial helper called from a parallel kernel) and 0.3 s of a mu(I)
# layer with the corrected shear rate (the moment matrix's inverse after the pair sums) and
# the corrected viscous Laplacian (the fourth moments' tensor in the matrix's pair weights):
# the pair sums, the equation of state, the stress's constants and the corrections
RUN = """
import hashlib, sys
import numpy as np
from solver.run import Simulation
from solver.scene import load_scene
out = []
for name, overrides in (("hydrostatic-tank-2d", ("numerics.end_time=0.3",)),
                        ("column-collapse-3d", ("physics.collisional_stress=true", "numerics.d0=0.2",
                                                "numerics.max_steps=5")),
                        ("periodic-incline-2d", ("physics.frictional_stress=true", "gravity.slope_deg=24.0",
                                                 "numerics.d0=0.005", "numerics.end_time=0.3",
                                                 "frictional_stress.shear_rate='corrected'",
                                                 "frictional_stress.laplacian='corrected'"))):
    sim = Simulation(load_scene(name, overrides))
    sim.run(handle_signals=False)
    s = sim.state
    out.append(hashlib.sha256(np.ascontiguousarray(s.position).tobytes()
                              + np.ascontiguousarray(s.velocity).tobytes()
                              + np.ascontiguousarray(s.pressure).tobytes()).hexdigest())
import solver.kernels.operators as op
print(" ".join(out), op.gradient.stats.cache_hits and "loaded" or "compiled")
"""


def _run(cache_dir: Path) -> tuple[str, str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), NUMBA_NUM_THREADS="1", PYTHONPATH=str(REPO))
    done = subprocess.run([sys.executable, "-c", RUN], cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    *hashes, how = done.stdout.split()
    return " ".join(hashes), how


@pytest.mark.slow
def test_compiled_and_cached_kernels_give_identical_runs(tmp_path):
    compiled, how_first = _run(tmp_path)
    loaded, how_second = _run(tmp_path)
    assert (how_first, how_second) == ("compiled", "loaded")
    assert loaded == compiled


def test_kernel_cache_directory_follows_the_kernel_sources(tmp_path, monkeypatch):
    import solver.kernels as kernels
    from solver.kernels import operators

    assert operators.gradient._cache._cache_path.startswith(kernels.CACHE_DIR)
    assert kernels.CACHE_DIR.endswith(f"solver-kernels-{kernels.sources_fingerprint()}")
    # an edit of any source file of the package (here a copy of it) changes the fingerprint
    copy = tmp_path / "kernels"
    copy.mkdir()
    for path in Path(kernels.__file__).parent.glob("*.py"):
        (copy / path.name).write_bytes(path.read_bytes())
    monkeypatch.setattr(kernels, "__file__", str(copy / "__init__.py"))
    before = kernels.sources_fingerprint()
    (copy / "weight.py").write_text((copy / "weight.py").read_text() + "\n# edited\n")
    assert kernels.sources_fingerprint() != before
