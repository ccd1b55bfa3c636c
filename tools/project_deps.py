"""Print the project's runtime and test dependencies from pyproject.toml, one per line.

The Makefile installs them before building the project without build isolation.
"""

import sys

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

with open("pyproject.toml", "rb") as f:
    project = tomllib.load(f)["project"]
deps = list(project["dependencies"]) + list(project["optional-dependencies"]["test"])
sys.stdout.write("\n".join(deps) + "\n")
