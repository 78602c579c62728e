"""``python -m sph_slepc``: the command line (``cli.main``), after the process-wide settings that
must precede NumPy's import (``runtime.set_environment_defaults``)."""
import sys

from .runtime import set_environment_defaults

set_environment_defaults()

from .cli import main  # noqa: E402  (NumPy is first imported here, after the settings)

sys.exit(main(sys.argv[1:]))
