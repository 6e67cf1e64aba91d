from setuptools import find_packages, setup

package_name = "uuv_planner"

setup(
    name=package_name,
    version="0.16.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "casadi", "matplotlib", "tqdm", "uuv_sim", "uuv_feedback", "uuv_msgs_py", "osqp", "dask", "distributed"],
    zip_safe=True,
    maintainer="UUV-USV risk-aware control maintainers",
    maintainer_email="uuv@example.org",
    description="RA-SAA(+FB) risk-aware trajectory optimisation with CVaR constraints (CasADi/IPOPT), baselines, Monte Carlo evaluation, planner node.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["uuv_planner_node = uuv_planner.planner_node:main",
                                      "uuv_method_node = uuv_planner.method_node:main"]},
)
