"""The OpenCL back end: codegen.py (IR -> C), program.py (the whole source), runtime.py
(device, cache, kernels, tiles)."""
