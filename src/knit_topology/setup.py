from setuptools import find_packages, setup

package = "knit_topology"

setup(
    name=package,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package: ["patterns/*", "profiles/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package]),
        ("share/" + package, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="knit twin team",
    maintainer_email="knit-twin@example.com",
    description="Pattern alphabet and knitout parsing into a knit topology; the pattern node.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={"console_scripts": ["pattern_node = knit_topology.pattern_node:main"]},
)
