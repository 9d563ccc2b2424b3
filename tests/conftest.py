"""Test-wide settings.

Under CI (CI set in the environment) hypothesis runs derandomized: the same
examples on every run, so a red build always reproduces. Locally it explores
new examples each run and keeps the failures it finds in .hypothesis/.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
