"""What the commands share about their arguments (plain Python: no NumPy, PETSc or MPI), so that
the subcommands, which live with their stage, need not import ``cli``: argparse's answer as an
exit status, PETSc options split into a dictionary, the exit status of PETSc's input errors, the
one-line failure."""
from __future__ import annotations

import sys

#: PETSc error codes that mean a bad option value (exit 2): ARG_WRONG, ARG_OUTOFRANGE,
#: ARG_INCOMP, ARG_UNKNOWN_TYPE, USER_INPUT.
PETSC_INPUT_ERRORS = (62, 63, 75, 86, 95)


class UsageError(ValueError):
    pass


def fail(comm, message: str, status: int, program: str = "sph_slepc") -> int:
    """``program: message`` on rank 0's stderr, then ``status`` on every rank, once rank 0 has said
    it (a rank that returned at once would let mpiexec end the job before rank 0's line got out)."""
    if comm.rank == 0:
        print(f"{program}: {message}", file=sys.stderr, flush=True)
    comm.Barrier()
    return status


def parse_subcommand(parser, argv: list[str]):
    """(``parser.parse_args(argv)``, None), or (None, the exit status) when argparse answered
    itself: 0 after ``--help``, 2 after refusing the arguments (its one-line message on stderr)."""
    try:
        return parser.parse_args(argv), None
    except SystemExit as stop:
        return None, (2 if stop.code else 0)


def scan_options(argv: list[str], options: dict[str, int], set_option, unknown) -> list[str]:
    """Walk ``argv`` (after the case file): each ``--name`` of ``options`` (name -> how many values
    it takes, 0 or 1; ``--name=value`` too) goes to ``set_option(name, value)``; ``unknown(word)``
    is the UsageError's text for another ``--word``; the rest are PETSc options, returned in order
    once their syntax is checked."""
    petsc, i = [], 0
    while i < len(argv):
        word, value = argv[i], None
        if word.startswith("--"):
            word, eq, value = word.partition("=")
            if word not in options:
                raise UsageError(unknown(word))
            if options[word] and not eq:
                if i + 1 >= len(argv):
                    raise UsageError(f"{word} needs a value")
                value, i = argv[i + 1], i + 1
            elif not options[word] and eq:
                raise UsageError(f"{word} takes no value")
            set_option(word, value)
        else:
            petsc.append(word)
        i += 1
    split_petsc_options(petsc)  # their syntax, before any heavy work
    return petsc


def progress_seconds(value: str) -> float | None:
    """``--progress``'s value: seconds (a number ≥ 0) between progress lines, or None for ``off``."""
    if value == "off":
        return None
    try:
        seconds = float(value)
    except ValueError:
        seconds = -1.0
    if not seconds >= 0.0:
        raise UsageError(f"--progress: seconds (a number ≥ 0) or off, not {value!r}")
    return seconds


def petsc_error_message(exc) -> str:
    """``PETSc/SLEPc error N: <PETSc's own last line>`` of a ``PETSc.Error`` (its text without the
    traceback's rank prefixes), and the exit status: 2 for a bad option value, else 1."""
    why = [line.lstrip("[0123456789] ") for line in str(exc).splitlines()[1:] if line.strip()]
    status = 2 if exc.ierr in PETSC_INPUT_ERRORS else 1
    return f"PETSc/SLEPc error {exc.ierr}: {why[-1] if why else exc}", status


def split_petsc_options(argv: list[str]) -> dict[str, str]:
    """``['-eps_tol', '1e-8', '-eps_view']`` -> ``{'eps_tol': '1e-8', 'eps_view': ''}``."""
    out, i = {}, 0
    while i < len(argv):
        key = argv[i]
        if not _is_option(key):
            raise UsageError(f"PETSc option expected, got {key!r} (options look like -eps_tol 1e-8)")
        value = ""
        if i + 1 < len(argv) and not _is_option(argv[i + 1]):
            value = argv[i + 1]
            i += 1
        out[key.lstrip("-")] = value
        i += 1
    return out


def _is_option(word: str) -> bool:
    if not word.startswith("-") or len(word) < 2:
        return False
    try:
        float(word)
        return False  # a negative number is a value
    except ValueError:
        return True
