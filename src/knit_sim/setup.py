from setuptools import find_packages, setup

package = "knit_sim"

setup(
    name=package,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package: ["scenes/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package]),
        ("share/" + package, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="knit twin team",
    maintainer_email="knit-twin@example.com",
    description="Dynamic Material Splines mechanics (consistent mass, continuous energy, bindings); scenes and the DMS sim node.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={"console_scripts": ["sim_node = knit_sim.sim_node:main"]},
)
