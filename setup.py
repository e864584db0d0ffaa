"""Package discovery: benchbench, plus the top-level plugins/ and conf/ folders installed as packages."""

from setuptools import find_packages, setup

# the built-in plugins and the Hydra configs keep their top-level folders in the project and
# install as benchbench_plugins and benchbench_conf, found next to their modules at run time
MAPPED = {"benchbench_plugins": "plugins", "benchbench_conf": "conf"}

packages = find_packages(include=["benchbench", "benchbench.*"])
for package, folder in MAPPED.items():
    packages += [package, *(f"{package}.{sub}" for sub in find_packages(folder))]

setup(packages=packages, package_dir=MAPPED)
