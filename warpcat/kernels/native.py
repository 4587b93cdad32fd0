"""Native snippets of the element-once block kernel: vector loads of its packed records, the bits of
an integer stored in a float, and shared-tile writes without a barrier.

Warp indexes an array through its runtime strides in 64-bit arithmetic and loads a vector one
component at a time, since it cannot assume the record's alignment: a 32-byte record of the
element-once kernel took 8 scalar loads and about a dozen integer instructions for its address
(``cuobjdump -sass``, docs/performance.md). These loaders take the record's place in 32-bit
arithmetic and, on a GPU, load it in 16-byte pieces through the read-only cache (``__ldg``); on
the CPU they copy it component by component. The values are the same as ``a[line, i]``.

They assume what the engine guarantees for the arrays it packs (:mod:`warpcat.engine.block`): contiguous
rows of whole records, allocated by Warp (256-byte aligned, so every 16-byte piece is aligned), at
most 2**31 components, and read-only during the launch (the read-only cache is not coherent with
writes made during a launch).
"""

import warp as wp

#: the packed records' vector types by precision
VEC8 = {"float32": wp.types.vector(8, wp.float32), "float64": wp.types.vector(8, wp.float64)}
VEC4F = {"float32": wp.types.vector(4, wp.float32), "float64": wp.types.vector(4, wp.float64)}
VEC8_F32, VEC8_F64, VEC4_F32, VEC4_F64 = VEC8["float32"], VEC8["float64"], VEC4F["float32"], VEC4F["float64"]


def _snippet(ctype: str, n: int, piece: str, per_piece: int, two_d: bool) -> str:
    """The C++/CUDA body of a loader of ``n`` components of ``ctype`` in pieces of ``per_piece``
    (CUDA vector type ``piece``); ``two_d``: the record is ``a[line, i]``, else ``a[i]``."""
    flat = "(line * a.shape[1] + i)" if two_d else "i"
    names = "xyzw"
    lines = [f"const {ctype}* q = reinterpret_cast<const {ctype}*>(a.data) + {n} * {flat};",
             f"wp::vec_t<{n}, {ctype}> r;",
             "#if defined(__CUDA_ARCH__)",
             f"const {piece}* p = reinterpret_cast<const {piece}*>(q);"]
    for c in range(n // per_piece):
        lines.append(f"const {piece} x{c} = __ldg(p + {c});")
        lines += [f"r.c[{c * per_piece + k}] = x{c}.{names[k]};" for k in range(per_piece)]
    lines += ["#else", f"for (int k = 0; k < {n}; ++k) r.c[k] = q[k];", "#endif", "return r;"]
    return "\n".join(lines)


@wp.func_native(_snippet("float", 8, "float4", 4, True))
def load8_f32(a: wp.array2d(dtype=VEC8_F32), line: int, i: int) -> VEC8_F32:
    """a[line, i], a record of 8 float32."""
    ...


@wp.func_native(_snippet("float", 4, "float4", 4, True))
def load4_f32(a: wp.array2d(dtype=VEC4_F32), line: int, i: int) -> VEC4_F32:
    """a[line, i], a record of 4 float32."""
    ...


@wp.func_native(_snippet("double", 8, "double2", 2, True))
def load8_f64(a: wp.array2d(dtype=VEC8_F64), line: int, i: int) -> VEC8_F64:
    """a[line, i], a record of 8 float64."""
    ...


@wp.func_native(_snippet("double", 4, "double2", 2, True))
def load4_f64(a: wp.array2d(dtype=VEC4_F64), line: int, i: int) -> VEC4_F64:
    """a[line, i], a record of 4 float64."""
    ...


@wp.func_native(_snippet("int", 4, "int4", 4, False))
def load4_i32(a: wp.array(dtype=wp.vec4i), i: int) -> wp.vec4i:
    """a[i], four int32."""
    ...


LOADERS = {"float32": (load8_f32, load4_f32), "float64": (load8_f64, load4_f64)}


@wp.func_native("""
union { float f; int i; } u;
u.f = x;
return u.i;
""")
def float_bits_f32(x: wp.float32) -> int:
    """The int32 whose bits x holds (block_element's ``_bits_as_floats``)."""
    ...


@wp.func_native("""
union { double f; long long i; } u;
u.f = x;
return (int)u.i;
""")
def float_bits_f64(x: wp.float64) -> int:
    """The integer below 2**31 whose bits x holds, as int32 (block_element's ``_bits_as_floats``)."""
    ...


FLOAT_BITS = {"float32": float_bits_f32, "float64": float_bits_f64}


@wp.func_native("""
WP_TILE_SYNC();
""")
def block_sync():
    """A barrier of the thread block (Warp's tile barrier: ``__syncthreads`` on a GPU, a switch of
    the lanes' fibers on the CPU). Every lane of the block must reach it the same number of times."""
    ...


# The body of a shared-tile write without a barrier (make one per tile type with wp.func_native:
# a snippet's tile argument is the tile itself, not a copy). Warp's own tile writes end with a
# barrier each; the block kernels write their tiles with this and place the barriers themselves.
TILE_PUT = "if (has) t.data(wp::tile_coord(i)) = value;"
