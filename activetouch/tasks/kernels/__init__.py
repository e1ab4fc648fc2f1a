"""Compiled (numba) kernels of the episode engines.

Imported only when an engine runs, so that importing a task does not load
numba (and its compiler). Each kernel fuses the per-tap array passes of its
engine into one loop over a belief held in cache, and reproduces numpy's
summation order wherever a sum feeds a decision or a stored number, so the
engines' results are bit for bit those of their numpy reference paths.
"""
