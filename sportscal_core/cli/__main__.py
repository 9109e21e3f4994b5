"""Run the CLI as ``python -m sportscal_core.cli``."""
import sys

from . import main

sys.exit(main())
