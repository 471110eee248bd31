"""Shared by the closed-loop tests: fly a mission loop to its end."""

from ssm.simulation import fly_to_end as run_to_end  # noqa: F401  (the tests' name for it)
