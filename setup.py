# Do not run directly: catkin_python_setup() in CMakeLists.txt uses this file.
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import find_packages, setup

setup_args = generate_distutils_setup(
    # croprow_ros1, croprow_ros1.nodes and every other subpackage (segmentation, control, ...).
    packages=find_packages(where='.', include=['croprow_ros1', 'croprow_ros1.*']),
    package_dir={'': '.'},
    package_data={'croprow_ros1.evaluation': ['data/*.csv']},
)

setup(**setup_args)
