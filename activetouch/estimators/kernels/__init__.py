"""Compiled (numba) kernels of the estimators.

Imported only when a likelihood is evaluated, so that importing a task (or
the estimators) does not load numba and its compiler. Each kernel computes
exactly what the numpy code it replaces computes, bit for bit, and checks
that it does before it is used.
"""
