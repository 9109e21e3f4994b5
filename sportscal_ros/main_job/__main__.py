"""``python -m sportscal_ros.main_job``."""
from .cli import main

raise SystemExit(main())
