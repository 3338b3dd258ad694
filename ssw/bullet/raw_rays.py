"""``rayTestBatch`` without the Python result tuples: Bullet's C API called through ctypes.

``pybullet.rayTestBatch`` answers each ray with a tuple of five (two of them 3-tuples), about
13k Python objects per 1081-beam scan, and the laser reads one float of each. The C API
behind it (``b3CreateRaycastBatchCommandInit`` ... ``b3GetRaycastInformation``, exported by
pybullet's own extension module) fills an array of ``b3RayHitInfo`` structs; here that array
is copied with one memmove into a buffer the caller keeps (``RawRays.hits_into``). The rays,
the filter mask, the thread count and Bullet's ray test are the same as ``rayTestBatch``'s:
only the conversion is skipped (measured on the bench scene, one core: 1.06 ms vs 1.37 ms
per scan, median of 40 chunks).

The C API needs the client's ``b3PhysicsClientHandle``, which pybullet keeps in a private
array (``sPhysicsClients1``, indexed by ``physicsClientId``). Its address is read from the
extension module's ELF symbol table (its offset from an exported function, whose address
ctypes gives). A slot is trusted only when it holds a ``PhysicsDirect`` object (its first
word is that class's vtable, whose address the symbol table also gives): DIRECT clients.
Anything else - another platform, a stripped or different pybullet build, a GUI client, a
self-test that disagrees with ``rayTestBatch`` - makes ``RawRays.open`` return None with the
reason, and the caller uses ``rayTestBatch``.
"""

from __future__ import annotations

import ctypes
import mmap
import struct
import sys
from functools import lru_cache

import numpy as np
import pybullet as pb

#: Symbols read from the extension module's symbol table.
_CLIENTS = "sPhysicsClients1"
_DIRECT_VTABLE = "_ZTV13PhysicsDirect"
_ANCHOR = "b3GetRaycastInformation"  # exported: ctypes gives its address -> the load base
#: pybullet's MAX_RAY_INTERSECTION_BATCH_SIZE_STREAMING: most rays one batch may hold.
MAX_RAYS = 16 * 1024
#: sizeof(struct b3RayHitInfo): double fraction, int body, int link, double[3] pos, double[3]
#: normal = 64 bytes = 8 doubles; the fraction is the first.
_HIT_DOUBLES = 8
_HIT_BYTES = 8 * _HIT_DOUBLES

_SH = np.dtype(
    [
        ("name", "<u4"), ("type", "<u4"), ("flags", "<u8"), ("addr", "<u8"), ("offset", "<u8"),
        ("size", "<u8"), ("link", "<u4"), ("info", "<u4"), ("align", "<u8"), ("entsize", "<u8"),
    ]
)  # fmt: skip
_SYM = np.dtype(
    [("name", "<u4"), ("info", "u1"), ("other", "u1"), ("shndx", "<u2"), ("value", "<u8"),
     ("size", "<u8")]
)  # fmt: skip
_SHT_SYMTAB = 2


class _RayInfo(ctypes.Structure):
    """struct b3RaycastInformation { int m_numRayHits; struct b3RayHitInfo* m_rayHits; }"""

    _fields_ = [("n", ctypes.c_int), ("hits", ctypes.c_void_p)]


def elf_symbols(path: str, names: tuple[str, ...]) -> dict[str, tuple[int, int]]:
    """(value, size) of the named symbols in an ELF64 little-endian file's .symtab."""
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        if mm[:4] != b"\x7fELF" or mm[4] != 2 or mm[5] != 1:
            raise OSError(f"{path}: not an ELF64 little-endian file")
        (shoff,) = struct.unpack_from("<Q", mm, 0x28)
        (shnum,) = struct.unpack_from("<H", mm, 0x3C)
        sections = np.frombuffer(mm, dtype=_SH, count=shnum, offset=shoff).copy()
        want = {n.encode(): n for n in names}
        out: dict[str, tuple[int, int]] = {}
        for s in sections[sections["type"] == _SHT_SYMTAB]:
            strs = sections[s["link"]]
            strtab = mm[int(strs["offset"]) : int(strs["offset"] + strs["size"])]
            syms = np.frombuffer(
                mm, dtype=_SYM, count=int(s["size"]) // _SYM.itemsize, offset=int(s["offset"])
            ).copy()
            for off, value, size in zip(syms["name"], syms["value"], syms["size"], strict=True):
                if off:
                    key = strtab[off : strtab.find(b"\0", off)]
                    if key in want:
                        out[want[key]] = (int(value), int(size))
        return out


@lru_cache(maxsize=1)
def _library() -> tuple[ctypes.CDLL, int, int, int] | str:
    """(pybullet's library with typed C functions, address of the client array, its length,
    PhysicsDirect's vtable address), or why the C API cannot be used here."""
    if sys.platform != "linux" or ctypes.sizeof(ctypes.c_void_p) != 8:
        return f"needs 64-bit Linux, this is {sys.platform}"
    path = pb.__file__
    try:
        syms = elf_symbols(path, (_CLIENTS, _DIRECT_VTABLE, _ANCHOR))
        lib = ctypes.CDLL(path)  # the module already loaded: dlopen returns the same image
        anchor = ctypes.cast(getattr(lib, _ANCHOR), ctypes.c_void_p).value
    except (OSError, AttributeError) as e:
        return f"pybullet's C API is not reachable: {e}"
    missing = [n for n in (_CLIENTS, _DIRECT_VTABLE, _ANCHOR) if n not in syms]
    if missing or not anchor:
        return f"{path}: symbol(s) {', '.join(missing) or _ANCHOR} not found"
    base = anchor - syms[_ANCHOR][0]
    vp, i32 = ctypes.c_void_p, ctypes.c_int
    for name, res, args in (
        ("b3CreateRaycastBatchCommandInit", vp, [vp]),
        ("b3RaycastBatchSetNumThreads", None, [vp, i32]),
        ("b3RaycastBatchAddRays", None, [vp, vp, vp, vp, i32]),
        ("b3RaycastBatchSetCollisionFilterMask", None, [vp, i32]),
        ("b3SubmitClientCommandAndWaitStatus", vp, [vp, vp]),
        ("b3GetStatusType", i32, [vp]),
        ("b3GetRaycastInformation", None, [vp, ctypes.POINTER(_RayInfo)]),
    ):
        try:
            fn = getattr(lib, name)
        except AttributeError:
            return f"{path}: {name} not exported"
        fn.restype, fn.argtypes = res, args
    clients, nbytes = syms[_CLIENTS]
    # A vtable symbol starts with offset-to-top and typeinfo; objects point 16 bytes in.
    return lib, base + clients, nbytes // 8, base + syms[_DIRECT_VTABLE][0] + 16


class RawRays:
    """Hit fractions of ray batches for one DIRECT client, read straight from Bullet."""

    def __init__(self, client: int, lib: ctypes.CDLL, slot: int, vtable: int) -> None:
        self.client = client
        self._lib = lib
        self._slot = slot
        self._vtable = vtable
        self._info = _RayInfo()
        self._info_ref = ctypes.byref(self._info)
        self._status_ok: int | None = None
        self._bound: int | None = None  # the handle the self-test ran on

    @classmethod
    def open(cls, client: int) -> tuple[RawRays | None, str]:
        """(rays, "") for a DIRECT client whose results match ``rayTestBatch``'s, else
        (None, why not)."""
        found = _library()
        if isinstance(found, str):
            return None, found
        lib, clients, n_clients, vtable = found
        if not 0 <= client < n_clients:
            return None, f"client id {client} outside pybullet's table of {n_clients}"
        rays = cls(client, lib, clients + 8 * client, vtable)
        if rays._handle() is None:
            return None, f"client {client} is not a DIRECT client"
        # Self-test: one batch through both paths (rays that miss and hit the floor box or
        # whatever the client holds) must give the same fractions; its status is the one
        # every later batch must report.
        frm = np.array([[0.0, 0.0, 0.5], [0.0, 0.0, 0.5], [100.0, 100.0, 100.0]])
        to = np.array([[0.0, 0.0, -0.5], [3.0, 4.0, 0.5], [100.0, 100.0, 101.0]])
        expect = np.array([h[2] for h in pb.rayTestBatch(frm, to, physicsClientId=client)])
        got, status = rays._cast(frm, to, 1, -1)
        if got is None or not np.array_equal(got, expect):
            return None, "self-test: the C API's hit fractions differ from rayTestBatch's"
        rays._status_ok = status
        rays._bound = rays._handle()
        return rays, ""

    def _handle(self) -> int | None:
        """The client's PhysicsDirect pointer, or None (disconnected, or not DIRECT)."""
        h = ctypes.c_void_p.from_address(self._slot).value
        if not h or ctypes.c_void_p.from_address(h).value != self._vtable:
            return None
        return h

    def _submit(
        self, frm_addr: int, to_addr: int, n: int, threads: int, mask: int
    ) -> tuple[int, int, int]:
        """Cast the n rays whose (n, 3) float64 C-ordered ends lie at the two addresses;
        returns (address of the n ``b3RayHitInfo`` results, how many, the batch's status).
        The results stay valid until the client's next command. Low level: the Hokuyo hands
        in the addresses of buffers it keeps, which spares the per-call array checks (the
        caller guarantees n <= MAX_RAYS and the layout)."""
        h = self._handle()
        if h is None or (self._bound is not None and h != self._bound):
            raise RuntimeError(f"pybullet client {self.client} is no longer connected")
        lib = self._lib
        cmd = lib.b3CreateRaycastBatchCommandInit(h)
        lib.b3RaycastBatchSetNumThreads(cmd, threads)
        lib.b3RaycastBatchAddRays(h, cmd, frm_addr, to_addr, n)
        lib.b3RaycastBatchSetCollisionFilterMask(cmd, mask)
        st = lib.b3SubmitClientCommandAndWaitStatus(h, cmd)
        if not st:
            return 0, 0, -1
        status = lib.b3GetStatusType(st)
        lib.b3GetRaycastInformation(h, self._info_ref)
        return (self._info.hits or 0), self._info.n, status

    def hits_into(
        self, frm_addr: int, to_addr: int, n: int, threads: int, mask: int, dst_addr: int
    ) -> None:
        """``_submit`` and copy the n results (8 float64 each, the hit fraction first) to
        ``dst_addr``; raises if the batch failed or came back short."""
        hits, got, status = self._submit(frm_addr, to_addr, n, threads, mask)
        if got != n or not hits or status != self._status_ok:
            raise RuntimeError(
                f"pybullet client {self.client}: ray batch failed (status {status}, "
                f"{got} of {n} results)"
            )
        ctypes.memmove(dst_addr, hits, n * _HIT_BYTES)

    def _cast(
        self, frm: np.ndarray, to: np.ndarray, threads: int, mask: int
    ) -> tuple[np.ndarray | None, int]:
        n = len(frm)
        frm = np.ascontiguousarray(frm, dtype=np.float64)
        to = np.ascontiguousarray(to, dtype=np.float64)
        hits, got, status = self._submit(frm.ctypes.data, to.ctypes.data, n, threads, mask)
        if got != n or not hits:
            return None, status
        buf = np.empty((n, _HIT_DOUBLES))
        ctypes.memmove(buf.ctypes.data, hits, n * _HIT_BYTES)
        return buf[:, 0].copy(), status

    def fractions(self, frm: np.ndarray, to: np.ndarray, threads: int, mask: int) -> np.ndarray:
        """Hit fractions (n,) of the rays frm[i] -> to[i] ((n, 3) world [m]); 1.0: no hit."""
        if len(frm) > MAX_RAYS:
            raise ValueError(f"RawRays: {len(frm)} rays in one batch, at most {MAX_RAYS}")
        frac, status = self._cast(frm, to, threads, mask)
        if frac is None or status != self._status_ok:
            raise RuntimeError(
                f"pybullet client {self.client}: ray batch failed (status {status}, "
                f"{self._info.n} of {len(frm)} results)"
            )
        return frac
