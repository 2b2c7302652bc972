from setuptools import find_packages, setup

package_name = 'iajr_bringup'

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
    description='IAJR hardware bring-up: IR calibration, bench spinner identification, '
                'CSV run recorder and run plots.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'calibrate_ir = iajr_bringup.calibrate_ir:main',
            'bench_identify = iajr_bringup.bench_identify:main',
            'recorder = iajr_bringup.recorder:main',
            'plot_run = iajr_bringup.plot_run:main',
        ],
    },
)
