from setuptools import find_packages, setup

package_name = 'iajr_control'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='iajr developers',
    maintainer_email='iajr@example.org',
    description='IAJR spinner identification, feedback linearization and spring compensators (ROS-free core), thesis studies, and the control node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            # '<executable> = iajr_control.<module>:main',
            'control_node = iajr_control.control_node:main',
            'iajr-study = iajr_control.studies.cli:main',
        ],
    },
)
