"""The lane-change benchmark: scenarios, the runner, tables, figures and the CLI.

Every primitive set meets the same seeded scenarios; results are returned as
records for library use and printed as the paper's Tables 1-2 by ``plan-bench``.
"""
