from setuptools import find_packages, setup

package = "knit_bench"

setup(
    name=package,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package]),
        ("share/" + package, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="knit twin team",
    maintainer_email="knit-twin@example.com",
    description="knit bench: the measurements behind the README figures of the knit twin (accuracy, cost, latency, limits, links).",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
)
