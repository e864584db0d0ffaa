"""Package discovery: benchbench, plus the top-level plugins/, conf/ and results/records/ folders installed as packages."""

from setuptools import find_packages, setup

# the built-in plugins, the Hydra configs and the reference records keep their top-level folders in
# the project and install as benchbench_plugins, benchbench_conf and benchbench_reference, found
# next to their modules at run time
MAPPED = {"benchbench_plugins": "plugins", "benchbench_conf": "conf", "benchbench_reference": "results/records"}

packages = find_packages(include=["benchbench", "benchbench.*"])
for package, folder in MAPPED.items():
    packages += [package, *(f"{package}.{sub}" for sub in find_packages(folder))]

setup(packages=packages, package_dir=MAPPED)
