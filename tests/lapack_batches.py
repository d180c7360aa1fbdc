"""What jaxlib's CPU LAPACK kernels would split over XLA's thread pool, read from a lowered graph (test helper).

jaxlib/cpu/lapack_kernels.cc (GetLapackBatchChunkSize, ParallelBatchMap; jaxlib 0.10.2) runs a batched call in
pieces on the intra-op pool when batch x cost_per_matrix >= 2e5 FLOP and the pool has more than one thread,
and blocks the calling pool thread until the pieces are done: two such calls at once on a two-thread pool
deadlock (jaxses.sweep, module docstring). cost_per_matrix: rows x cols x min(rows, cols) for getrf, rows x
cols x rows of the right-hand side for trsm (left side), x 3 for complex types.
"""

import re

import numpy as np

MIN_WORK = 200_000  # kMinWorkPerTask

_CALL = re.compile(r"stablehlo\.custom_call @(lapack_\w+)\(([^)]*)\)[^\n]*?: \(([^)]*)\) ->")


def _dims(shape):
    return [int(d) for d in re.findall(r"(\d+)x", shape)]


def lapack_calls(text):
    """[(target, batch, cost)] of every LAPACK custom call in a lowered graph's StableHLO text."""
    out = []
    for m in _CALL.finditer(text):
        target, operands = m.group(1), [s.strip() for s in m.group(3).split(",")]
        complex_ = "complex" in operands[0]
        if "trsm" in target and len(operands) > 1:
            d = _dims(operands[1])  # the right-hand side y
            rows, cols = d[-2], d[-1]
            cost = rows * cols * rows
        else:
            d = _dims(operands[0])
            rows, cols = d[-2], d[-1]
            cost = rows * cols * min(rows, cols)
        batch = int(np.prod(d[:-2])) if len(d) > 2 else 1
        out.append((target, batch, cost * (3 if complex_ else 1)))
    return out


def split_calls(text):
    """The LAPACK calls of the graph that jaxlib would split over the thread pool (batch > 1 and batch x cost
    >= 2e5 FLOP)."""
    return [c for c in lapack_calls(text) if c[1] > 1 and c[1] * c[2] >= MIN_WORK]
