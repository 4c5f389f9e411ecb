"""Compiled kernels (numba): optional accelerations of numpy reference paths.

Each module here is the compiled twin of a numpy function in a physics or model module and is
loaded only through :func:`rollmatch._kernels.loader.compiled`, which returns ``None`` without
numba or with ``ROLLMATCH_NUMBA=0``. Kernels import only each other and :mod:`rollmatch.core`.
"""
