from setuptools import find_packages, setup

package_name = 'iajr_hw_bridge'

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
    description='Serial protocol to the Arduino Due firmware, the hardware bridge node and an emulated Due on a pseudo-terminal.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bridge_node = iajr_hw_bridge.bridge_node:main',
            'emulated_due = iajr_hw_bridge.emulated_due:main',
        ],
    },
)
