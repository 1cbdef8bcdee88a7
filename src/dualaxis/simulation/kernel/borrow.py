"""``borrow(x)``: the same arrays without their reference count, for the compiled loop.

numba counts references to arrays: every array a stage receives is increfed and
decrefed, an atomic operation each, and the stages are called a dozen times per sample
with several arrays each. Measured: ~90 such operations, 300-500 ns per sample whatever
the number of candidates (a 64-candidate block paid 5-8 ns per candidate-step for them).
``borrow`` returns views of arrays (also inside tuples) whose *meminfo* is null, so
that numba's reference counting compiles to nothing for them. The caller must keep the
owning arrays alive (reference them after the loop) while the views are used.
"""

from __future__ import annotations

from numba import types
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

__all__ = ["borrow"]


def _convert(context, builder, ty, val):
    if isinstance(ty, types.Array):
        src = make_array(ty)(context, builder, value=val)
        dst = make_array(ty)(context, builder)
        populate_array(
            dst,
            data=src.data,
            shape=src.shape,
            strides=src.strides,
            itemsize=src.itemsize,
            meminfo=None,
        )
        return dst._getvalue()
    if isinstance(ty, types.BaseTuple):
        vals = [
            _convert(context, builder, t, builder.extract_value(val, i))
            for i, t in enumerate(ty.types)
        ]
        return context.make_tuple(builder, ty, vals)
    context.nrt.incref(builder, ty, val)
    return val


@intrinsic
def borrow(typingctx, x):
    """Views of the arrays in ``x`` (an array, or a tuple holding arrays) without a
    reference count; anything else is returned as it is."""

    def codegen(context, builder, sig, args):
        return _convert(context, builder, sig.args[0], args[0])

    return x(x), codegen
