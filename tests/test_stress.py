"""The stress suite's fast probes (``sph_slepc.stress``): every probe checks the tool's
behaviour against an independent value (Eq. (20), a dense brute-force matrix, scaling laws,
exit codes and files).  In-process probes run serially and under ``mpiexec -n 2`` (collective
over COMM_WORLD, the same outcome on every rank); probes that launch the command line run in
the serial pass only, as tests/test_cli.py does."""
import os

import pytest

from sph_slepc.config import CaseError, load_case

SERIAL = int(os.environ.get("OMPI_COMM_WORLD_SIZE", os.environ.get("PMI_SIZE", "1"))) == 1


@pytest.mark.parametrize("text,key,value", [
    ("solve: {tol: 1e-10}", "tol", 1e-10),
    ("solve: {tol: 1E-8}", "tol", 1e-8),
    ("solve: {tol: 5.e-3}", "tol", 5e-3),
    ("kernel: {h_over_dr: .5}", "h_over_dr", 0.5),
    ("kernel: {h_over_dr: 1.5E+0}", "h_over_dr", 1.5),
    ("particles: {kind: lattice, dim: 1, n: 4, spacing: 1e-3}", "spacing", 1e-3),
    ("particles: {kind: lattice, dim: 1, n: 4, jitter: 2e-1}", "jitter", 0.2),
])
def test_numbers_as_people_write_them_are_numbers(tmp_path, text, key, value):
    path = tmp_path / "case.yaml"
    path.write_text("particles: {kind: lattice, dim: 1, n: 4}\n" * ("particles" not in text) + text + "\n")
    case = load_case(str(path))
    got = {"tol": case.solve.tol, "h_over_dr": case.kernel.h_over_dr,
           "spacing": case.particles.spacing, "jitter": case.particles.jitter}[key]
    assert got == value and isinstance(got, float)


def test_a_number_out_of_range_is_refused_naming_key_allowed_and_given(tmp_path):
    path = tmp_path / "case.yaml"
    path.write_text("particles: {kind: lattice, dim: 1, n: 4, jitter: -2e+3}\n")
    with pytest.raises(CaseError) as err:
        load_case(str(path))
    message = str(err.value)
    assert str(path) in message and "particles.jitter" in message and "[0.0, 0.5)" in message
    assert "-2000.0" in message and "\n" not in message
