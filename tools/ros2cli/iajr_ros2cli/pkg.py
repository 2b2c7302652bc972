"""``ros2 pkg``: executables, list, prefix; and the ament index helpers ``ros2 run`` uses."""

import os


class PackageNotFound(Exception):
    def __init__(self, package_name):
        super().__init__(package_name)
        self.package_name = package_name


def get_package_names():
    from ament_index_python import get_packages_with_prefixes
    return list(get_packages_with_prefixes().keys())


def get_prefix_path(package_name):
    """The install prefix of ``package_name`` from the ament index, or None."""
    from ament_index_python import PackageNotFoundError, get_package_prefix
    try:
        return get_package_prefix(package_name)
    except (PackageNotFoundError, ValueError):
        return None


def get_executable_paths(*, package_name):
    """Executable files under ``<prefix>/lib/<package_name>`` (sorted walk, no dot-dirs)."""
    prefix = get_prefix_path(package_name)
    if prefix is None:
        raise PackageNotFound(package_name)
    base = os.path.join(prefix, 'lib', package_name)
    paths = []
    for dirpath, dirnames, filenames in os.walk(base):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith('.'))
        for filename in sorted(filenames):
            path = os.path.join(dirpath, filename)
            if os.path.isfile(path) and os.access(path, os.X_OK):
                paths.append(path)
    return paths


# --------------------------------------------------------------------------- verbs
def _executables(args):
    names = [args.package_name] if args.package_name is not None else get_package_names()
    for name in sorted(names):
        try:
            paths = get_executable_paths(package_name=name)
        except PackageNotFound:
            raise RuntimeError(f"Package '{name}' not found")
        for path in sorted(paths):
            print(path if args.full_path else f'{name} {os.path.basename(path)}')


def _list(args):
    for name in sorted(get_package_names()):
        print(name)


def _prefix(args):
    prefix = get_prefix_path(args.package_name)
    if prefix is None:
        return 'Package not found'
    if args.share:
        print(os.path.join(prefix, 'share', args.package_name))
    else:
        print(prefix)


def add_parser(subparsers, make_group):
    parser, verbs = make_group(subparsers, 'pkg', 'Various package related sub-commands')

    p = verbs.add_parser('executables', help='Output a list of package specific executables',
                         description='Output a list of package specific executables')
    p.add_argument('package_name', nargs='?', help='The package name')
    p.add_argument('--full-path', action='store_true', default=False,
                   help='Show full path of each executable')
    p.set_defaults(func=_executables)

    p = verbs.add_parser('list', help='Output a list of available packages',
                         description='Output a list of available packages')
    p.set_defaults(func=_list)

    p = verbs.add_parser('prefix', help='Output the prefix path of a package',
                         description='Output the prefix path of a package')
    p.add_argument('package_name', help='The package name')
    p.add_argument('--share', action='store_true',
                   help='Show share directory for the package')
    p.set_defaults(func=_prefix)
    return parser
