"""Build of the optional C++ force module (everything else is in setup.cfg).

``exudyn_bevel.multibody._native`` is handed to Exudyn as a plain C++ function pointer,
which works only when it shares pybind11's internals with Exudyn's own module: the same
pybind11 internals version (pybind11 2.13.6, pinned in pyproject.toml) and the same
compiler / library / ABI tag. Exudyn 1.13.6's Linux wheels carry
``__pybind11_internals_v4_gcc_libstdcpp_cxxabi1019__``; EXUDYN_BEVEL_PYBIND11_ABI overrides
the ABI part for another Exudyn build. If the module fails to build, or at run time does not
share the internals, the compiled path falls back to Exudyn symbolic functions.
"""
import os
import sys

from setuptools import Extension, setup

try:
    import pybind11
except ImportError:  # no build isolation and no pybind11: no native module
    pybind11 = None

abi = os.environ.get("EXUDYN_BEVEL_PYBIND11_ABI", "_cxxabi1019")
ext_modules = []
if pybind11 is not None and sys.platform.startswith("linux"):
    ext_modules.append(Extension(
        "exudyn_bevel.multibody._native",
        ["exudyn_bevel/multibody/_native.cpp"],
        include_dirs=[pybind11.get_include()],
        language="c++",
        define_macros=[("PYBIND11_BUILD_ABI", f'"{abi}"')],
        # -ffp-contract=off: no fused multiply-add, the same arithmetic as the Python kernel
        extra_compile_args=["-std=c++17", "-O2", "-ffp-contract=off", "-fvisibility=hidden"],
        optional=True,
    ))

setup(ext_modules=ext_modules)
