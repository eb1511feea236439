"""One SNode tree per engine.

Taichi gives each batch of fields made after the first kernel launch an SNode tree
of its own, and a process holds only a few hundred trees: a test session or a study
that builds many simulations would run out (and the CPU backend segfaults then).  So
every field of an engine is declared through a FieldAllocator, placed in one
FieldsBuilder, and finalised once; ``destroy`` frees the tree.
"""
import taichi as ti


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
        """Every field back to zero, as the tree was when finalised."""
        for f in self.placed:
            f.fill(0)

    def destroy(self) -> None:
        if self.tree is not None:
            self.tree.destroy()
            self.tree = None
