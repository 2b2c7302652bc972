"""PEP 517 build backend for iajr-ros2cli: setuptools when it can build wheels, else a tiny
built-in wheel writer.

setuptools (65.5, pinned for colcon) needs the separate ``wheel`` package for ``bdist_wheel``,
which the project venv does not have, so ``pip install --no-build-isolation tools/ros2cli``
would fail. Then this module writes the (pure-Python, py3-none-any) wheel itself from the
``[project]`` table of pyproject.toml: the package directory, METADATA, WHEEL,
entry_points.txt, top_level.txt and RECORD. With ``wheel`` installed everything goes to
``setuptools.build_meta`` unchanged.
"""

import base64
import hashlib
import io
import os
import tarfile
import zipfile

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib

HERE = os.path.dirname(os.path.abspath(__file__))


def _setuptools_can_build_wheels():
    try:
        import setuptools.build_meta  # noqa: F401
        import wheel.bdist_wheel  # noqa: F401
    except ImportError:
        return False
    return True


if _setuptools_can_build_wheels():
    from setuptools.build_meta import *  # noqa: F401,F403
else:
    def _project():
        with open(os.path.join(HERE, 'pyproject.toml'), 'rb') as f:
            data = tomllib.load(f)
        return data['project'], data.get('tool', {}).get('setuptools', {})

    def _names():
        project, _ = _project()
        dist = project['name'].replace('-', '_')
        return project, dist, project['version']

    def _metadata_files():
        project, dist, version = _names()
        meta = ['Metadata-Version: 2.1', f"Name: {project['name']}", f'Version: {version}']
        if 'description' in project:
            meta.append(f"Summary: {project['description']}")
        if 'requires-python' in project:
            meta.append(f"Requires-Python: {project['requires-python']}")
        if isinstance(project.get('license'), dict) and 'text' in project['license']:
            meta.append(f"License: {project['license']['text']}")
        for req in project.get('dependencies', []):
            meta.append(f'Requires-Dist: {req}')
        body = ''
        readme = project.get('readme')
        if isinstance(readme, str) and os.path.exists(os.path.join(HERE, readme)):
            meta.append('Description-Content-Type: text/markdown')
            with open(os.path.join(HERE, readme), encoding='utf-8') as f:
                body = '\n' + f.read()
        scripts = project.get('scripts', {})
        entry_points = '[console_scripts]\n' + ''.join(
            f'{k} = {v}\n' for k, v in scripts.items())
        _, tool = _project()
        packages = tool.get('packages', [])
        return {
            'METADATA': '\n'.join(meta) + '\n' + body,
            'WHEEL': 'Wheel-Version: 1.0\nGenerator: iajr _build_backend\n'
                     'Root-Is-Purelib: true\nTag: py3-none-any\n',
            'entry_points.txt': entry_points,
            'top_level.txt': ''.join(p.split('.')[0] + '\n' for p in packages),
        }

    def _package_files():
        _, tool = _project()
        for package in tool.get('packages', []):
            root = os.path.join(HERE, *package.split('.'))
            for name in sorted(os.listdir(root)):
                if name.endswith('.py'):
                    rel = '/'.join(package.split('.') + [name])
                    with open(os.path.join(root, name), 'rb') as f:
                        yield rel, f.read()

    def _record_line(path, data):
        digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b'=')
        return f'{path},sha256={digest.decode()},{len(data)}'

    def get_requires_for_build_wheel(config_settings=None):
        return []

    def get_requires_for_build_sdist(config_settings=None):
        return []

    def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
        _, dist, version = _names()
        dist_info = f'{dist}-{version}.dist-info'
        os.makedirs(os.path.join(metadata_directory, dist_info), exist_ok=True)
        for name, text in _metadata_files().items():
            with open(os.path.join(metadata_directory, dist_info, name), 'w',
                      encoding='utf-8') as f:
                f.write(text)
        return dist_info

    def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
        _, dist, version = _names()
        dist_info = f'{dist}-{version}.dist-info'
        filename = f'{dist}-{version}-py3-none-any.whl'
        records = []
        with zipfile.ZipFile(os.path.join(wheel_directory, filename), 'w',
                             zipfile.ZIP_DEFLATED) as whl:
            entries = list(_package_files()) + [
                (f'{dist_info}/{name}', text.encode('utf-8'))
                for name, text in _metadata_files().items()]
            for path, data in entries:
                whl.writestr(zipfile.ZipInfo(path, date_time=(2024, 1, 1, 0, 0, 0)), data)
                records.append(_record_line(path, data))
            records.append(f'{dist_info}/RECORD,,')
            whl.writestr(zipfile.ZipInfo(f'{dist_info}/RECORD', date_time=(2024, 1, 1, 0, 0, 0)),
                         '\n'.join(records) + '\n')
        return filename

    def build_sdist(sdist_directory, config_settings=None):
        _, dist, version = _names()
        base = f'{dist}-{version}'
        filename = f'{base}.tar.gz'
        with tarfile.open(os.path.join(sdist_directory, filename), 'w:gz') as tar:
            for rel in ['pyproject.toml', '_build_backend.py', 'README.md']:
                if os.path.exists(os.path.join(HERE, rel)):
                    tar.add(os.path.join(HERE, rel), arcname=f'{base}/{rel}')
            for rel, data in _package_files():
                info = tarfile.TarInfo(f'{base}/{rel}')
                info.size = len(data)
                tar.addfile(info, io.BytesIO(data))
            pkg_info = _metadata_files()['METADATA'].encode('utf-8')
            info = tarfile.TarInfo(f'{base}/PKG-INFO')
            info.size = len(pkg_info)
            tar.addfile(info, io.BytesIO(pkg_info))
        return filename
