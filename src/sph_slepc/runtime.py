"""Process-wide settings that libraries read once, when they are first imported, as plain data;
this module imports none of them, so that an entry point can apply the settings first.

``NUMPY_MADVISE_HUGEPAGE`` (NumPy's own switch, "Global state" in its reference): with "1", the
Linux default, NumPy asks for transparent huge pages (``madvise(MADV_HUGEPAGE)``) for every
array of 4 MiB or more.  The rows of -L are written once, block by block, into such arrays of
about 12 bytes a non-zero, so the run pays for faulting those pages in: on the 2-core Firecracker
VM this project is measured on, a huge page's first touch cost about 2.5 s a GiB against 0.4 s
a GiB for 4 KiB pages, and 3-D N = 216 000 assembled -L and P_ρ in one pass of 4.0-4.2 s
against 5.3-6.2 s, while a product with the matrix took 1-4 % longer (4-7 % at 3-D N = 10⁶,
where the whole run came out even; docs/solvers.md §4).
Where huge pages fault in fast (bare metal), ``NUMPY_MADVISE_HUGEPAGE=1`` in the environment
wins over this default."""
from __future__ import annotations

import os

#: Environment variables set, when unset, before NumPy is imported (see the module's docstring).
ENVIRONMENT_DEFAULTS = {"NUMPY_MADVISE_HUGEPAGE": "0"}


def set_environment_defaults(environ=None):
    """Each of ``ENVIRONMENT_DEFAULTS`` that ``environ`` (``os.environ``) lacks is set; a value
    already there wins.  Returns ``environ``.  Only an effect before NumPy's first import."""
    environ = os.environ if environ is None else environ
    for key, value in ENVIRONMENT_DEFAULTS.items():
        environ.setdefault(key, value)
    return environ
