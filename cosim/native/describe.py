"""What a native host needs to start this Python: printed as ``key=value`` lines.

    python -I describe.py

Runs on its own, on any Python 3.8 or newer. ``flexrobot build`` records its output in each FMU
(resources/flexrobot-native/python.txt); the FMU's loader runs it on ``FLEXROBOT_PYTHON``.
"""

import os
import sys
import sysconfig


def libpython() -> str:
    """The shared libpython of this interpreter, or "" for a Python without one."""
    with open("/proc/self/maps") as maps:  # the library this process runs on, when it runs on one
        for line in maps:
            path = line.split(maxsplit=5)[-1].strip()
            if os.path.basename(path).startswith("libpython"):
                return path
    # a statically linked interpreter (Debian's) beside the shared library of the same build
    name = sysconfig.get_config_var("INSTSONAME") or ""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    for folder in (libdir, os.path.join(libdir, sysconfig.get_config_var("MULTIARCH") or "")):
        if ".so" in name and os.path.isfile(os.path.join(folder, name)):
            return os.path.join(folder, name)
    return ""


def describe() -> dict:
    return {"executable": sys.executable, "libpython": libpython(),
            "version": "%d.%d" % sys.version_info[:2], "prefix": sys.prefix}


if __name__ == "__main__":
    for key, value in describe().items():
        print(f"{key}={value}")
