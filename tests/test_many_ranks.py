"""Many ranks, same answers: one case run by ``mpiexec -n P python -m sph_slepc`` for P = 1, 2, 3,
4 and 8 (oversubscribed on a small machine) gives the same κ, λ's and error estimates, for a periodic
lattice, a free surface with p = 0, a tank with mirror walls, a box with extrapolated walls (a
non-symmetric operator: κ_eig and κ₂) and a particle file.  Each rank count splits the set at
other particles, so halos, surface detection, wall images and the reductions all cross rank
boundaries differently.  Serial pytest pass only (the runs are subprocesses)."""
import os
import shutil
import subprocess
import sys

import pytest
import yaml

from sph_slepc.output.results import read_results

pytestmark = pytest.mark.skipif(
    int(os.environ.get("OMPI_COMM_WORLD_SIZE", os.environ.get("PMI_SIZE", "1"))) > 1,
    reason="subprocess tests run in the serial pass only",
)

RANKS = (1, 2, 3, 4, 8)
TOL = 1e-10
DATA = os.path.join(os.path.dirname(__file__), "..", "cases", "data")
LATTICE = {"kind": "lattice", "dim": 2, "jitter": 0.2}
CASES = {
    "periodic": {**LATTICE, "n": 12},
    "free-surface-dirichlet": {**LATTICE, "n": 14, "periodic": False, "free_surface": "dirichlet"},
    "tank-mirror": {**LATTICE, "n": 12, "periodic": False, "free_surface": "dirichlet",
                    "walls": {"model": "mirror", "sides": ["x-", "x+", "y-"]}},
    "walls-extrapolated": {**LATTICE, "n": 10, "periodic": False, "walls": {"model": "extrapolated"}},
    "file": {"kind": "file", "path": os.path.abspath(os.path.join(DATA, "disordered-2d-n20.vtu")), "dim": 2,
             "spacing": 1.0},  # a free surface (no box)
}


def _run(tmp_path, name, particles, ranks):
    case = tmp_path / f"{name}.yaml"
    case.write_text(yaml.safe_dump({"name": name, "particles": particles,
                                    "kernel": {"name": "wendland-c2", "h_over_dr": 2.0},
                                    "solve": {"tol": TOL}, "output": {"plots": False, "report": False}}))
    out = tmp_path / f"{name}-{ranks}.h5"
    cmd = [shutil.which("mpiexec"), "-n", str(ranks), sys.executable, "-m", "sph_slepc", str(case),
           "--output", str(out), "--quiet"]
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_MCA_btl_vader_single_copy_mechanism="none",
               OMPI_MCA_mpi_yield_when_idle="1")  # 8 ranks on fewer cores: waiting ranks give the core up
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, f"{name} on {ranks} ranks: {done.stderr[-2000:]}"
    return read_results(str(out))


@pytest.mark.parametrize("name", list(CASES))
def test_one_three_and_eight_ranks_agree(tmp_path, name):
    runs = {p: _run(tmp_path, name, CASES[name], p) for p in RANKS}
    one = runs[1]
    for p, r in runs.items():
        assert r["mpi_size"] == p and r["n_particles"] == one["n_particles"]
        for key in ("lambda_min", "lambda_max"):
            s = r["solver"][key]
            # the accuracy asked for, on every rank count, and the values within both estimates
            assert s["relative_error_estimate"] <= s["tol"] == TOL, (p, key, s["relative_error_estimate"])
            ref = one["solver"][key]
            gap = abs(complex(r[key]) - complex(one[key])) / abs(complex(one[key]))
            assert gap <= s["relative_error_estimate"] + ref["relative_error_estimate"] + 1e-12, (p, key, gap)
        assert r["condition_number"] == pytest.approx(one["condition_number"], rel=TOL)
        if not one["symmetric"]:
            assert r["condition_number_2"] == pytest.approx(one["condition_number_2"], rel=TOL)
            assert r["asymmetry"] == pytest.approx(one["asymmetry"], rel=1e-12)
        assert r["nnz"] == one["nnz"] and r["n_components"] == one["n_components"]
