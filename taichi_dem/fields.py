"""One SNode tree per engine.

Taichi gives each batch of fields made after the first kernel launch an SNode tree
of its own, and a process holds only a few hundred trees: a test session or a study
that builds many simulations would run out (and the CPU backend segfaults then).  So
every field of an engine is declared through a FieldAllocator, placed in one
FieldsBuilder, and finalised once; ``destroy`` frees the tree.
"""
import taichi as ti


ZERO_AT_ONCE = 32  # fields a zeroing kernel unrolls (Taichi warns beyond 32)


@ti.kernel
def _zero(fields: ti.template()):
    for f in ti.static(fields):
        for I in ti.grouped(f):
            f[I] = ti.cast(0, f.dtype)


class FieldAllocator:
    def __init__(self):
        self.builder = ti.FieldsBuilder()
        self.tree = None
        self.placed = []  # every field, in the order placed

    def field(self, dtype, shape=()):
        f = ti.field(dtype)
        self.place(shape, f)
        return f

    def vector(self, n: int, dtype, shape=()):
        f = ti.Vector.field(n, dtype)
        self.place(shape, f)
        return f

    def place(self, shape, *fields, column_major: bool = False) -> None:
        """Place fields side by side (one record per index) in a dense block.  A 2-D
        block is row-major (f[i, k] beside f[i, k + 1]) unless ``column_major``
        (f[i, k] beside f[i + 1, k])."""
        shape = tuple(shape) if isinstance(shape, (tuple, list)) else (shape,)
        self.placed.extend(fields)
        if shape == ():
            self.builder.place(*fields)
        elif column_major and len(shape) == 2:
            self.builder.dense(ti.j, shape[1]).dense(ti.i, shape[0]).place(*fields)
        else:
            self.builder.dense(ti.axes(*range(len(shape))), shape).place(*fields)

    def finalize(self) -> None:
        self.tree = self.builder.finalize()

    def zero(self) -> None:
        """Every field back to zero, as the tree was when finalised: a kernel per
        ZERO_AT_ONCE fields (a fill per field would compile one kernel each)."""
        for k in range(0, len(self.placed), ZERO_AT_ONCE):
            _zero(tuple(self.placed[k:k + ZERO_AT_ONCE]))

    def destroy(self) -> None:
        if self.tree is not None:
            self.tree.destroy()
            self.tree = None
