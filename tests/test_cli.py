"""The command line as a user meets it: real processes, real files (serial pytest run only:
the CLI is launched as a subprocess, with and without mpiexec)."""
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml

from sph_slepc.output.results import read_results

pytestmark = pytest.mark.skipif(
    int(os.environ.get("OMPI_COMM_WORLD_SIZE", os.environ.get("PMI_SIZE", "1"))) > 1,
    reason="subprocess tests run in the serial pass only",
)

GOOD = {
    "name": "cli",
    "particles": {"kind": "lattice", "dim": 2, "n": 10, "periodic": True},
    "kernel": {"name": "wendland-c2", "h_over_dr": 2.0},
    "solve": {"spectrum": "full"},
    "output": {"plots": False},
}


def sph(args, cwd, ranks=None):
    cmd = [sys.executable, "-m", "sph_slepc", *args]
    if ranks:
        cmd = [shutil.which("mpiexec"), "-n", str(ranks), *cmd]
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_MCA_btl_vader_single_copy_mechanism="none")
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300, env=env)


def case_file(folder, data, name="case.yaml"):
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_a_case_runs_and_writes_its_results(tmp_path):
    case = case_file(tmp_path, GOOD)
    done = sph([str(case), "--output", "out/r.h5"], tmp_path)
    assert done.returncode == 0, done.stderr
    for word in ("lambda_min", "lambda_max", "condition_number"):
        assert word in done.stdout
    r = read_results(str(tmp_path / "out/r.h5"))
    assert r["n_particles"] == 100 and r["dim"] == 2 and r["mpi_size"] == 1
    assert r["case"] == case.read_text()
    assert r["particles"]["positions"].shape == (100, 2)
    assert r["particles"]["volumes"].shape == (100,)
    assert len(r["spectrum"]["eigenvalues"]) == 100
    assert r["condition_number"] == pytest.approx(r["lambda_max"] / r["lambda_min"])
    assert r["theory"]["condition_number_exact"] == pytest.approx(r["condition_number"], rel=1e-8)
    for name in ("lambda_min", "lambda_max"):
        s = r["solver"][name]
        assert s["converged_reason"] in ("CONVERGED_TOL", "CONVERGED_USER", "CONVERGED_ERROR_ESTIMATE")
        assert s["relative_error_estimate"] <= s["tol"] == 1e-10
        exact = r["theory"][f"{name}_exact"]
        assert abs(s["value"] / exact - 1) <= s["tol"]  # the accuracy asked for, delivered
    assert {"petsc_version", "slepc_version", "sph_slepc_version"} <= set(r)
    assert not [f for f in os.listdir(tmp_path / "out") if ".tmp-" in f]
    report = (tmp_path / "out/r.md").read_text()
    assert f"{r['condition_number']:.12g}" in report and "report written to" in done.stdout


def test_two_ranks_under_mpiexec_give_the_serial_answer(tmp_path):
    case = case_file(tmp_path, {**GOOD, "particles": {**GOOD["particles"], "jitter": 0.2}})
    one = sph([str(case), "--output", "one.h5"], tmp_path)
    two = sph([str(case), "--output", "two.h5"], tmp_path, ranks=2)
    assert one.returncode == 0 and two.returncode == 0, two.stderr
    assert two.stdout.count("condition_number =") == 1  # rank 0 speaks
    r1, r2 = read_results(str(tmp_path / "one.h5")), read_results(str(tmp_path / "two.h5"))
    assert r2["mpi_size"] == 2
    assert r2["condition_number"] == pytest.approx(r1["condition_number"], rel=1e-10)
    np.testing.assert_array_equal(r1["particles"]["positions"], r2["particles"]["positions"])
    np.testing.assert_allclose(r1["spectrum"]["eigenvalues"], r2["spectrum"]["eigenvalues"], atol=1e-12)


BAD = [
    ({**GOOD, "colour": "red"}, "colour", "unknown key"),
    ({**GOOD, "particles": {**GOOD["particles"], "n": "ten"}}, "particles.n", "integer"),
    ({**GOOD, "particles": {**GOOD["particles"], "n": 1}}, "particles.n", "≥ 2"),
    ({**GOOD, "particles": {**GOOD["particles"], "dim": 4}}, "particles.dim", "[1, 3]"),
    ({**GOOD, "particles": {**GOOD["particles"], "jitter": 0.7}}, "particles.jitter", "[0.0, 0.5)"),
    ({**GOOD, "particles": {**GOOD["particles"], "packing": "bcc"}}, "particles.packing", "dim 3"),
    ({**GOOD, "particles": {"kind": "grid"}}, "particles.kind", "lattice, file"),
    ({**GOOD, "kernel": {"name": "wendland"}}, "kernel.name", "wendland-c2"),
    ({**GOOD, "kernel": {"h_over_dr": -1}}, "kernel.h_over_dr", "(0, 20]"),
    ({**GOOD, "solve": {"tol": 0.5}}, "solve.tol", "number"),
    ({**GOOD, "solve": {"spectrum": "some"}}, "solve.spectrum", "none, full, density"),
    ({**GOOD, "particles": {"kind": "file", "path": "missing.vtu", "dim": 2, "spacing": 1.0}},
     "particles.path", "no such file"),
    ({**GOOD, "particles": {"kind": "lattice", "n": 10}}, "particles.dim", "missing"),
    ({**GOOD, "particles": {**GOOD["particles"], "n": 200}}, "solve.spectrum", "N ≤"),
    ({**GOOD, "particles": {**GOOD["particles"], "free_surface": "dirichlet"}}, "particles.free_surface",
     "periodic: false"),
    ({**GOOD, "particles": {**GOOD["particles"], "periodic": False, "free_surface": "robin"}},
     "particles.free_surface", "neumann, dirichlet"),
    ({**GOOD, "particles": {**GOOD["particles"], "periodic": False, "free_surface": "dirichlet",
                            "surface_criterion": "colour"}}, "particles.surface_criterion", "kernel-sum"),
    ({**GOOD, "particles": {**GOOD["particles"], "periodic": False, "free_surface": "dirichlet",
                            "surface_threshold": 1e-3}}, "particles.surface_criterion", "no particle is on"),
    ({**GOOD, "particles": {**GOOD["particles"], "n": 3, "periodic": False, "free_surface": "dirichlet"}},
     "particles.surface_criterion", "nothing is left to solve"),
    ({**GOOD, "particles": {**GOOD["particles"], "periodic": False, "free_surface": "dirichlet"},
      "solve": {"constant_mode": "pin"}}, "solve.constant_mode", "deflate"),
]


@pytest.mark.parametrize("data,key,allowed", BAD)
def test_bad_input_is_one_line_naming_file_and_key(tmp_path, data, key, allowed):
    case = case_file(tmp_path, data)
    done = sph([str(case)], tmp_path)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert str(case) in lines[0] and key in lines[0] and allowed in lines[0], lines[0]
    assert not (tmp_path / "results").exists() or not os.listdir(tmp_path / "results")


def test_unreadable_inputs_and_unwritable_output(tmp_path):
    bad_yaml = tmp_path / "bad.yaml"
    bad_yaml.write_text("particles: [unclosed\n")
    blocker = tmp_path / "file-not-folder"
    blocker.write_text("")
    not_points = tmp_path / "points.vtu"
    not_points.write_text("this is not a mesh")
    cases = [
        ([str(bad_yaml)], "not valid YAML"),
        ([str(tmp_path / "nothing.yaml")], "cannot read"),
        ([str(case_file(tmp_path, GOOD, "c1.yaml")), "--output", str(blocker / "r.h5")], "output.file"),
        ([str(case_file(tmp_path, {**GOOD, "particles": {"kind": "file", "path": "points.vtu", "dim": 2,
                                                         "spacing": 1.0}}, "c2.yaml"))], "particles.path"),
        ([str(case_file(tmp_path, GOOD, "c3.yaml")), "not-an-option"], "PETSc option"),
    ]
    for args, words in cases:
        done = sph(args, tmp_path)
        assert done.returncode == 2, (args, done.stderr)
        assert len(done.stderr.strip().splitlines()) == 1 and words in done.stderr, done.stderr


def test_non_convergence_fails_and_keeps_the_earlier_results(tmp_path):
    data = {**GOOD, "particles": {**GOOD["particles"], "n": 30}, "solve": {"tol": 1e-13}}
    case = case_file(tmp_path, data)
    assert sph([str(case), "--output", "r.h5"], tmp_path).returncode == 0
    before = {name: (tmp_path / name).read_bytes() for name in ("r.h5", "r.md")}  # results and report
    done = sph([str(case), "--output", "r.h5", "-eps_type", "krylovschur", "-eps_max_it", "1"], tmp_path)
    assert done.returncode == 1
    assert "DIVERGED_ITS" in done.stderr and "Traceback" not in done.stderr
    assert {name: (tmp_path / name).read_bytes() for name in before} == before
    assert sorted(os.listdir(tmp_path)) == ["case.yaml", "r.h5", "r.md"]  # the first run's, no temporaries


def test_the_projects_davidson_takes_the_eps_options_and_fails_loudly(tmp_path):
    """davidson-hypre reads ``-lambda_min_eps_nev``/``_ncv``/``_max_it`` itself: a value that is
    no number is one line and exit 2, too few steps DIVERGED_ITS and exit 1, no results either way."""
    data = {**GOOD, "particles": {**GOOD["particles"], "n": 30, "jitter": 0.2},
            "solve": {"tol": 1e-8, "lambda_min_method": "davidson-hypre"}}
    case = case_file(tmp_path, data)
    done = sph([str(case), "--output", "r.h5", "-lambda_min_eps_nev", "five"], tmp_path)
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "-lambda_min_eps_nev five" in done.stderr, done.stderr
    done = sph([str(case), "--output", "r.h5", "-lambda_min_eps_max_it", "1"], tmp_path)
    assert done.returncode == 1
    assert "DIVERGED_ITS" in done.stderr and "davidson" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "r.h5").exists()
    done = sph([str(case), "--output", "r.h5", "-lambda_min_eps_nev", "7", "-lambda_min_eps_ncv", "20"], tmp_path)
    assert done.returncode == 0, done.stderr
    import h5py

    with h5py.File(tmp_path / "r.h5") as f:
        attrs = f["solver/lambda_min"].attrs
        assert attrs["method"] == "davidson/hypre" and attrs["ncv"] == 20 and attrs["n_converged"] >= 6


def test_dry_run_prints_the_plan_and_computes_nothing(tmp_path):
    case = case_file(tmp_path, GOOD)
    done = sph([str(case), "--output", "r.h5", "--dry-run"], tmp_path)
    assert done.returncode == 0, done.stderr
    for word in ("plan: N = 100", "assembly", "lambda_min", "lambda_max", "peak memory", "this machine"):
        assert word in done.stdout
    assert not (tmp_path / "r.h5").exists()


def test_a_run_that_cannot_fit_is_refused_before_any_work(tmp_path):
    case = case_file(tmp_path, GOOD)
    assert sph([str(case), "--output", "r.h5"], tmp_path).returncode == 0
    before = (tmp_path / "r.h5").read_bytes()
    env_limit = dict(os.environ, SPH_SLEPC_MEMORY_LIMIT="1e6")  # 1 MB: nothing fits
    cmd = [sys.executable, "-m", "sph_slepc", str(case), "--output", "r.h5"]
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env_limit)
    assert done.returncode == 2
    line = done.stderr.strip()
    assert len(line.splitlines()) == 1 and "particles" in line and "GiB is available" in line, line
    assert "Traceback" not in done.stderr and done.stdout == ""
    assert (tmp_path / "r.h5").read_bytes() == before


@pytest.mark.parametrize("n, ranks, words", [
    (1000, None, ("non-zeros a rank", "run on at least", "64-bit indices")),  # N = 10⁹: a rank's rows pass 2³¹
    (1300, None, ("N = 2197000000", "64-bit indices")),  # N itself passes 2³¹
])
def test_a_run_past_petscs_indices_is_refused_by_the_plan(tmp_path, n, ranks, words):
    """A 3-D lattice whose non-zeros on one rank (about 269 a row × N) or whose N pass PETSc's
    32-bit indices: one line naming what to change (ranks, a 64-bit PETSc), exit 2, nothing
    assembled or written; ``--dry-run`` prints the same reason with the plan."""
    text = f"name: big\nparticles: {{kind: lattice, dim: 3, n: {n}, jitter: 0.2}}\n" \
           "kernel: {name: wendland-c2, h_over_dr: 2.0}\n"
    case = tmp_path / "big.yaml"
    case.write_text(text)
    env = dict(os.environ, SPH_SLEPC_MEMORY_LIMIT="1e30")  # the indices, not the memory, must refuse it
    cmd = [sys.executable, "-m", "sph_slepc", str(case), "--output", "r.h5"]
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 2, done.stderr
    line = done.stderr.strip()
    assert len(line.splitlines()) == 1 and line.startswith(f"sph_slepc: {case}: particles: "), line
    assert "2147483647" in line and all(w in line for w in words), line
    assert "Traceback" not in done.stderr and not (tmp_path / "r.h5").exists()
    dry = subprocess.run(cmd + ["--dry-run"], cwd=tmp_path, capture_output=True, text=True, timeout=120, env=env)
    assert dry.returncode == 0 and "PETSc's indices: " in dry.stdout and all(w in dry.stdout for w in words)


def test_dry_run_for_p_ranks_prints_their_plan_and_the_models_prediction(tmp_path):
    """``--dry-run --ranks P``: the plan for P ranks (not the one rank it runs on), the model's
    seconds per stage and whole, its memory a rank and efficiency; a slower network (the options)
    predicts a longer run; nothing computed or written."""
    text = "name: big\nparticles: {kind: lattice, dim: 3, n: 464, jitter: 0.2}\n" \
           "kernel: {name: wendland-c2, h_over_dr: 2.0}\n"  # N = 10⁸
    case = tmp_path / "big.yaml"
    case.write_text(text)
    done = sph([str(case), "--output", "r.h5", "--dry-run", "--ranks", "512"], tmp_path)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "plan: N = 99897344 on 512 ranks" in out and "model: 512 rank(s)" in out, out
    for word in ("lambda_min", "lambda_max", "output", "whole run", "parallel efficiency", "GiB a rank",
                 "hold the run on 512 rank(s)"):
        assert word in out, (word, out)
    assert "this machine" not in out and not (tmp_path / "r.h5").exists()
    whole = _model_seconds(out)
    slow = sph([str(case), "--dry-run", "--ranks", "512", "--network-latency", "1e-4", "--network-bandwidth=1e8"],
               tmp_path)
    assert slow.returncode == 0, slow.stderr
    assert "α = 0.0001 s, β = 1e+08 B/s" in slow.stdout
    assert _model_seconds(slow.stdout) > whole


def _model_seconds(out: str) -> float:
    """The model's whole run in seconds, from its line ``whole run    ~  2.23 min, ...``."""
    value, unit = out.split("whole run    ~")[1].split()[:2]
    return float(value) * {"s,": 1.0, "s;": 1.0, "min,": 60.0, "min;": 60.0}[unit]


@pytest.mark.parametrize("args, words", [
    (["--ranks", "64"], ("--ranks plans a run and needs --dry-run",)),
    (["--network-latency", "1e-6"], ("--network-latency plans a run and needs --dry-run",)),
    (["--dry-run", "--ranks", "0"], ("--ranks: a whole number of ranks ≥ 1, not '0'",)),
    (["--dry-run", "--ranks", "many"], ("--ranks: a whole number",)),
    (["--dry-run", "--network-bandwidth", "-5"], ("--network-bandwidth: bytes a second",)),
])
def test_the_plans_options_are_refused_in_one_line_without_dry_run_or_a_value(tmp_path, args, words):
    case = case_file(tmp_path, GOOD)
    done = sph([str(case), "--output", "r.h5", *args], tmp_path)
    assert done.returncode == 2 and done.stdout == ""
    line = done.stderr.strip()
    assert len(line.splitlines()) == 1 and all(w in line for w in words), line
    assert not (tmp_path / "r.h5").exists()


def test_dry_run_for_p_ranks_checks_petscs_indices_on_p_ranks(tmp_path):
    """3-D n = 300 (N = 2.7·10⁷, about 269 non-zeros a row: 7.3·10⁹): past 2³¹ − 1 a rank on 2
    ranks (the plan names at least 4), within it on 8."""
    text = "name: big\nparticles: {kind: lattice, dim: 3, n: 300, jitter: 0.2}\n" \
           "kernel: {name: wendland-c2, h_over_dr: 2.0}\n"
    case = tmp_path / "big.yaml"
    case.write_text(text)
    few = sph([str(case), "--dry-run", "--ranks", "2"], tmp_path)
    assert few.returncode == 0, few.stderr
    assert "PETSc's indices: about 3.63e+09 non-zeros a rank on 2 rank(s)" in few.stdout, few.stdout
    assert "run on at least 4 ranks" in few.stdout
    more = sph([str(case), "--dry-run", "--ranks", "8"], tmp_path)
    assert more.returncode == 0, more.stderr
    assert "indices of this PETSc hold the run on 8 rank(s)" in more.stdout and "run on at least" not in more.stdout


def test_the_plans_rank_count_clears_the_index_limit():
    """``index_problem``'s advice: on the ranks it names, the same N fits PETSc's indices."""
    import re

    from sph_slepc.solve.plan import Plan

    limit = 2**31 - 1
    plan = Plan(n_particles=10**9, ranks=1, nnz_per_row=269.0)
    ranks = int(re.search(r"at least (\d+) ranks", plan.index_problem(limit)).group(1))
    assert 269.0 * 10**9 / ranks < limit
    assert Plan(n_particles=10**9, ranks=ranks, nnz_per_row=269.0).index_problem(limit) is None
    assert Plan(n_particles=10**6, ranks=1, nnz_per_row=269.0).index_problem(limit) is None


_ENTRY_POINT_THEN_NUMPY = {
    # ``python -m sph_slepc``
    "module": "import runpy\nrunpy.run_module('sph_slepc', run_name='__main__')",
    # the ``sph-slepc`` console script, as setuptools writes it
    "console script": "from sph_slepc.cli import entry_point\nentry_point()",
}
_THEN_NUMPY = """
import sys
assert "numpy" not in sys.modules  # the package itself imports no NumPy
sys.argv = ["sph_slepc", "--version"]
try:
{run}
except SystemExit:
    pass
import numpy.core.multiarray as m
print(m._get_madvise_hugepage())
"""


@pytest.mark.parametrize("entry", sorted(_ENTRY_POINT_THEN_NUMPY))
@pytest.mark.parametrize("user_value, numpy_sees", [(None, "False"), ("1", "True")])
def test_the_entry_points_set_numpy_pages_before_numpy_is_imported(entry, user_value, numpy_sees):
    """``python -m sph_slepc`` and the ``sph-slepc`` console script both turn NumPy's huge pages
    off before NumPy's import (``runtime.ENVIRONMENT_DEFAULTS``, docs/solvers.md §4); a value in
    the user's environment wins."""
    env = {k: v for k, v in os.environ.items() if k != "NUMPY_MADVISE_HUGEPAGE"}
    if user_value is not None:
        env["NUMPY_MADVISE_HUGEPAGE"] = user_value
    run = "\n".join("    " + line for line in _ENTRY_POINT_THEN_NUMPY[entry].splitlines())
    out = subprocess.run([sys.executable, "-c", _THEN_NUMPY.format(run=run)], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == numpy_sees
    assert out.stdout.splitlines()[0].startswith("sph_slepc ")  # the version line came first


def test_help_and_version(tmp_path):
    """``--help``: on stdout, exit 0, every option of a run described, the subcommands and the
    case-file reference named; ``--version``; no arguments: the help on stderr, exit 2."""
    done = sph(["--help"], tmp_path)
    assert done.returncode == 0 and done.stderr == ""
    for word in ("--output FILE", "--quiet", "--dry-run", "--progress SECONDS", "PETSc options", "-lambda_min_",
                 "docs/case-file.md", "theory", "compare", "stress", "paper", "Exit status"):
        assert word in done.stdout, word
    from sph_slepc import __version__

    version = sph(["--version"], tmp_path)
    assert version.returncode == 0 and version.stdout.strip() == f"sph_slepc {__version__}"
    bare = sph([], tmp_path)
    assert bare.returncode == 2 and "usage:" in bare.stderr and bare.stdout == ""
    console = shutil.which("sph-slepc", path=os.path.dirname(sys.executable))
    if console:  # installed with the package: it answers as python -m sph_slepc does
        out = subprocess.run([console, "--version"], capture_output=True, text=True)
        assert out.returncode == 0 and out.stdout == version.stdout


@pytest.mark.parametrize("args, words", [
    (["theroy", "--dim", "2"], "did you mean theory?"),
    (["CASE", "--outptu", "r.h5"], "unknown option --outptu (did you mean --output?)"),
    (["CASE", "--progress", "soon"], "--progress"),
    (["CASE", "--quiet=yes"], "--quiet takes no value"),
    (["--verison"], "did you mean --version?"),
])
def test_misspelled_commands_and_options_get_a_suggestion(tmp_path, args, words):
    case = case_file(tmp_path, GOOD)
    done = sph([str(case) if a == "CASE" else a for a in args], tmp_path)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert words in done.stderr, done.stderr
    assert not (tmp_path / "results").exists()


def test_a_misspelled_key_gets_a_suggestion(tmp_path):
    case = case_file(tmp_path, {**GOOD, "particles": {"kind": "lattice", "dim": 2, "n": 10, "periodc": True}})
    done = sph([str(case)], tmp_path)
    assert done.returncode == 2
    assert "particles.periodc: unknown key; did you mean periodic?" in done.stderr, done.stderr


def test_a_bad_case_through_run_sh_is_one_line(tmp_path):
    """``./run.sh CASE`` runs under mpiexec: Open MPI adds nothing to the program's one line."""
    run_sh = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "run.sh")
    bad_key = case_file(tmp_path, {**GOOD, "colour": "red"})
    good = case_file(tmp_path, GOOD, "good.yaml")
    # three times: the line must not lose a race with the ranks' exit (every rank waits for rank 0's line)
    for args, words in [([str(bad_key)], "colour: unknown key")] * 3 + [([str(good), "--", "--outptu"], "--outptu")]:
        # the environment as Python holds it, as a user's shell would pass it: without what an MPI
        # singleton of this test process may have set in the C environment (mpiexec refuses it)
        done = subprocess.run(["bash", run_sh, *args], cwd=tmp_path, capture_output=True, text=True, timeout=600,
                              env=dict(os.environ))
        assert done.returncode == 2, done.stderr
        lines = [line for line in done.stderr.splitlines() if not line.startswith(("run.sh: installing", "WARNING: "))]
        assert len(lines) == 1 and words in lines[0], done.stderr


def test_long_solves_print_their_progress(tmp_path):
    """``--progress 0``: a line at every check of the Lanczos run and every Davidson step, with the
    estimate, the one wanted and the time left; ``--progress off`` (and the default on a short
    solve): none."""
    data = {**GOOD, "particles": {**GOOD["particles"], "n": 40, "jitter": 0.2},
            "solve": {"tol": 1e-8, "lambda_min_method": "davidson-hypre", "lambda_max_method": "lanczos"}}
    case = case_file(tmp_path, data)
    done = sph([str(case), "--output", "r.h5", "--progress", "0"], tmp_path)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stdout.splitlines() if " step " in line]
    assert any(line.startswith("  lambda_max: lanczos step") for line in lines), done.stdout
    assert any(line.startswith("  lambda_min: davidson step") for line in lines), done.stdout
    assert all("(wanted " in line and ("left" in line or "unknown" in line) for line in lines)
    quiet = sph([str(case), "--output", "r2.h5", "--progress", "off"], tmp_path)
    assert quiet.returncode == 0 and " step " not in quiet.stdout


def test_a_lattice_case_without_eigenvalues_is_answered_by_the_theory(tmp_path):
    """``extremes: false`` on a perfect periodic lattice: Eq. (20) answers (no matrix is built),
    and the values are those a numerical run of the same lattice finds."""
    theory_only = case_file(tmp_path, {**GOOD, "solve": {"extremes": False}}, "theory.yaml")
    done = sph([str(theory_only), "--output", "t.h5"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert "no eigenvalue asked: the exact theory answers (Eq. (20))" in done.stdout
    assert "assembled -L" not in done.stdout and "assembly (no eigenvalue asked" in done.stdout
    numerical = sph([str(case_file(tmp_path, GOOD, "numerical.yaml")), "--output", "n.h5"], tmp_path)
    assert numerical.returncode == 0, numerical.stderr
    t, n = read_results(str(tmp_path / "t.h5")), read_results(str(tmp_path / "n.h5"))
    assert t["values_from"] == "theory" and n["values_from"] == "numerical"
    for key in ("lambda_min", "lambda_max", "condition_number"):
        assert t[key] == pytest.approx(n[key], rel=1e-10)
    assert "spectrum" not in t and not [k for k in t["solver"] if k.startswith("lambda")]
    assert set(t["solver"]["timings"]) == {"results", "theory"}  # no matrix, no solve
