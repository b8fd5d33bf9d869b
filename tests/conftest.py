"""Test-suite settings: property-based tests draw the same examples on every run."""

from hypothesis import settings

settings.register_profile("robofdc", derandomize=True)
settings.load_profile("robofdc")
