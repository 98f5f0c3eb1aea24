"""Build the optional C twin of the simulator's per-step arithmetic (simulator/_native.c); everything else is in
pyproject.toml. Without a C compiler the build of the extension is skipped (``optional``) and the
simulator runs its pure-Python plant, which gives the same results to the bit, more slowly."""
from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "simulator._native", ["simulator/_native.c"], optional=True,
    # Every operation must round as CPython's float operations do: no fused multiply-add, no
    # reassociation (GCC's default for C is -ffp-contract=fast), no -ffast-math.
    extra_compile_args=["-O2", "-ffp-contract=off", "-fno-builtin", "-fno-fast-math"])])
