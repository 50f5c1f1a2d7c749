"""The packages of the manta-sim distribution (the rest of its metadata is in pyproject.toml).

The packages are found as pyproject's `packages.find` found them (namespaces included: the C
sources' folders); docs/ becomes the package `manta._docs`, so that a wheel carries the pages
(`manta docs sitl` prints one) that a checkout reads in docs/ itself (manta/cli/docs.py)."""
from setuptools import find_namespace_packages, setup

setup(packages=find_namespace_packages(include=["manta*", "fmu*", "bridge*"]) + ["manta._docs"],
      package_dir={"manta._docs": "docs"})
