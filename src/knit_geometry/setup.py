from setuptools import find_packages, setup

package = "knit_geometry"

setup(
    name=package,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package: ["doc/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package]),
        ("share/" + package, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="knit twin team",
    maintainer_email="knit-twin@example.com",
    description="Rest-state geometry of any tying: bonding points, Catmull-Rom yarns, stitch bindings; the rest-state node.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={"console_scripts": ["rest_state_node = knit_geometry.rest_state_node:main"]},
)
