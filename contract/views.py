"""A 2-D view of a 1-D float array inside compiled kernels, for the kernels that keep their
matrices in one work array.

numba's ``reshape`` calls a helper of its runtime at every call (about 20 ns: as much as a small
kernel's arithmetic when a kernel makes a few views per call), and ``as_strided`` gives an array
of any layout, whose indexing then costs more in the hot loops. :func:`matrix_view` builds the
C-ordered view directly: the same data, the same owner, no copy.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array


@intrinsic
def matrix_view(typingctx, a, rows, cols):
    """matrix_view(a, rows, cols): a (1-D, C-contiguous, rows * cols entries, not checked) as a
    (rows, cols) array in C order that shares a's data (a.reshape((rows, cols)))."""
    if not (isinstance(a, types.Array) and a.ndim == 1 and a.layout == "C"
            and isinstance(rows, types.Integer) and isinstance(cols, types.Integer)):
        return None
    sig = types.Array(a.dtype, 2, "C", readonly=not a.mutable)(a, rows, cols)

    def codegen(context, builder, sig, args):
        ary = make_array(sig.args[0])(context, builder, args[0])
        out = make_array(sig.return_type)(context, builder)
        r = context.cast(builder, args[1], sig.args[1], types.intp)
        c = context.cast(builder, args[2], sig.args[2], types.intp)
        item = ary.itemsize
        populate_array(out, data=ary.data, shape=cgutils.pack_array(builder, [r, c]),
                       strides=cgutils.pack_array(builder, [builder.mul(c, item), item]),
                       itemsize=item, meminfo=ary.meminfo, parent=ary.parent)
        return impl_ret_borrowed(context, builder, sig.return_type, out._getvalue())

    return sig, codegen
