"""Benchmarks behind ``sportscal bench``: each module has ``add_arguments(parser)`` and ``run(args)``."""
