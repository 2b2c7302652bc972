"""Rewrite the build-machine include paths baked into the ros-jazzy-* wheels' CMake exports.

The wheels are built in a manylinux container whose Python lives in /opt/python/cp311-cp311;
their exported rosidl_generator_py targets list that Python's include directory and its numpy
include directory, which do not exist here, and CMake refuses targets with non-existent
INTERFACE_INCLUDE_DIRECTORIES. This rewrites them, inside the given virtual environment only,
to this interpreter's include directory and the venv's numpy. Idempotent: a second run finds
nothing to change.

Usage: python tools/patch_wheel_cmake.py VENV
"""
import pathlib
import sys
import sysconfig

BUILD_PREFIX = "/opt/python/cp311-cp311"


def main(venv: str) -> int:
    venv_path = pathlib.Path(venv).resolve()
    import numpy  # the venv's numpy (this script runs with the venv's interpreter)

    py_include = sysconfig.get_paths()["include"]
    np_include = numpy.get_include()
    replacements = {
        f"{BUILD_PREFIX}/include/python3.11": py_include,
        f"{BUILD_PREFIX}/lib/python3.11/site-packages/numpy/_core/include": np_include,
    }
    changed = 0
    for path in sorted(venv_path.glob("share/*/cmake/*.cmake")):
        text = path.read_text()
        if BUILD_PREFIX not in text:
            continue
        new = text
        for old, repl in replacements.items():
            new = new.replace(old, repl)
        if BUILD_PREFIX in new:
            print(f"[setup] ERROR: unknown build path left in {path}", file=sys.stderr)
            return 1
        path.write_text(new)
        changed += 1
    print(f"[setup] CMake exports: rewrote {changed} file(s) to {py_include} and {np_include}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
