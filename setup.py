"""Build the optional C kernels of the batched engine (everything else is in pyproject.toml).

``tropdeg/engine/_kernels.c`` is plain C loaded with ctypes (:mod:`tropdeg.engine.native`).  Without a C
compiler the build of this one file is skipped (``optional=True``) and tropdeg runs the same
algorithm in numpy, exactly, only slower.
"""

from setuptools import Extension, find_namespace_packages, setup

setup(
    # Every package under tropdeg/ is found, data folders too; the shipped fans live in fans/.
    packages=[
        *find_namespace_packages(include=["tropdeg", "tropdeg.*"], exclude=["*.__pycache__"]),
        "tropdeg.fans",
    ],
    package_dir={"tropdeg.fans": "fans"},
    ext_modules=[
        Extension(
            "tropdeg.engine._kernels",
            sources=["tropdeg/engine/_kernels.c"],
            extra_compile_args=["-O3", "-std=c11"],
            optional=True,
        )
    ]
)
