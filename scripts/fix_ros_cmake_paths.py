"""Point the ROS wheels' exported CMake targets at this interpreter's include directories.

The PyPI ROS 2 wheels were built in a manylinux container, and the CMake files they
install still name its interpreter, e.g. in
``share/std_msgs/cmake/export_std_msgs__rosidl_generator_pyExport.cmake``::

    INTERFACE_INCLUDE_DIRECTORIES "/opt/python/cp311-cp311/include/python3.11;
                                   /opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"

CMake refuses to generate a build that links such a target (``rosidl_generate_interfaces``
of a package depending on std_msgs does) while those directories do not exist.  This
rewrites, in every ``<prefix>/share/*/cmake/*.cmake``, the container's
``include/pythonX.Y`` to this interpreter's include directory (where Python.h is) and its
``lib/pythonX.Y/site-packages`` to this environment's site-packages.  Idempotent; run with
the venv's python after every pip install.  Exits non-zero, naming the files, if any
``/opt/python/`` path is left or the directories it would point to do not exist.

    python fix_ros_cmake_paths.py PREFIX
"""

import re
import sys
import sysconfig
from pathlib import Path

_INCLUDE = re.compile(r'/opt/python/[^/";]+/include/python3\.\d+t?(?=[";/]|$)')
_SITE = re.compile(r'/opt/python/[^/";]+/lib/python3\.\d+t?/site-packages(?=[";/]|$)')
MARK = '/opt/python/'


def export_files(prefix: Path) -> list[Path]:
    return sorted(prefix.glob('share/*/cmake/*.cmake'))


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.rsplit('\n\n', 1)[-1], file=sys.stderr)
        return 2
    prefix = Path(argv[1])
    include = sysconfig.get_path('include')
    site = sysconfig.get_path('platlib')
    if not (Path(include) / 'Python.h').is_file():
        print(f'fix_ros_cmake_paths: no Python.h in {include}: this interpreter has no '
              'development headers (on Debian/Ubuntu: apt-get install python3-dev)',
              file=sys.stderr)
        return 1
    changed, left = 0, []
    for path in export_files(prefix):
        text = path.read_text(encoding='utf-8')
        if MARK not in text:
            continue
        new = _SITE.sub(lambda _: site, _INCLUDE.sub(lambda _: include, text))
        if new != text:
            tmp = path.with_name(path.name + '.tmp')
            tmp.write_text(new, encoding='utf-8')
            tmp.replace(path)
            changed += 1
        if MARK in new:
            left.append(str(path))
    if left:
        print('fix_ros_cmake_paths: paths of the wheels\' build machine left in:\n  '
              + '\n  '.join(left), file=sys.stderr)
        return 1
    # every directory a rewritten target now names must exist, or CMake stops there
    missing = set()
    for path in export_files(prefix):
        for m in re.finditer(r'INTERFACE_INCLUDE_DIRECTORIES "([^"]*)"', path.read_text()):
            missing.update(d for d in m.group(1).split(';')
                           if d.startswith((include, site)) and not Path(d).is_dir())
    if missing:
        print('fix_ros_cmake_paths: include directories missing: ' + ', '.join(sorted(missing)),
              file=sys.stderr)
        return 1
    if changed:
        print(f'fix_ros_cmake_paths: {changed} CMake files now use {include} and {site}',
              file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
