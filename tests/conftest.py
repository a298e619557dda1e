"""Shared test configuration.

Under CI (the environment variable CI is set) hypothesis runs derandomized, so a submission's
result does not depend on which examples happened to be drawn; locally it explores freely.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
