from setuptools import find_packages, setup

package_name = "uuv_sim"

setup(
    name=package_name,
    version="0.16.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    package_data={package_name: ["config/*.yaml"]},
    install_requires=["setuptools", "numpy", "casadi", "uuv_msgs_py", "matplotlib"],
    zip_safe=True,
    maintainer="UUV-USV risk-aware control maintainers",
    maintainer_email="uuv@example.org",
    description="The UUV-USV plant: model (numpy and CasADi from one definition), uncertainty sampling, seeded scenarios, batched SDE and hybrid-tether simulation, simulator node.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["uuv_sim_node = uuv_sim.sim_node:main"]},
)
