from setuptools import find_packages, setup

package_name = 'iajr_sim'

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
    description='Simulated IAJR hardware: hybrid dynamics of the fixed-pivot spinner, basketball robot and tapping robot, motor and sensor models, and the sim node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            # '<executable> = iajr_sim.<module>:main',
            'sim_node = iajr_sim.sim_node:main',
        ],
    },
)
