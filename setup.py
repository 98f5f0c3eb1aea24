"""Build the optional C twins of the per-step arithmetic (simulator/_native.c, autopilot/_native.c,
shared/_framing.c);
everything else is in pyproject.toml. Without a C compiler their build is skipped (``optional``)
and the Python reference runs, which gives the same results to the bit, more slowly."""
from setuptools import Extension, setup

# Every operation must round as CPython's float operations do: no fused multiply-add (GCC's
# default for C is -ffp-contract=fast), libm's functions as CPython calls them rather than the
# compiler's rewrites (pow(x, 2) -> x * x, sin + cos -> sincos), no -ffast-math.
FLAGS = ["-O2", "-ffp-contract=off", "-fno-builtin", "-fno-fast-math"]

HEADER = "shared/_cpython_float.h"   # CPython's float semantics, shared by both

setup(ext_modules=[
    Extension("simulator._native", ["simulator/_native.c"], depends=[HEADER],
              include_dirs=["shared"], optional=True, extra_compile_args=FLAGS),
    Extension("autopilot._native", ["autopilot/_native.c"], depends=[HEADER],
              include_dirs=["shared"], optional=True, extra_compile_args=FLAGS),
    Extension("shared._framing", ["shared/_framing.c"], optional=True, extra_compile_args=FLAGS),
])
