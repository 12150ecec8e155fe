"""Build the optional C kernels of the batched engine (everything else is in pyproject.toml).

``tropdeg/_kernels.c`` is plain C loaded with ctypes (:mod:`tropdeg.native`).  Without a C
compiler the build of this one file is skipped (``optional=True``) and tropdeg runs the same
algorithm in numpy, exactly, only slower.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "tropdeg._kernels",
            sources=["tropdeg/_kernels.c"],
            extra_compile_args=["-O3", "-std=c11"],
            optional=True,
        )
    ]
)
