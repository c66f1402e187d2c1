"""fTetWild, repeatable, in a child process: ``python ftetwild_worker.py PARENT_PID INPUT.npz OUTPUT.npz``.

Run as a plain script by :mod:`plugins.tet_diffusion.mesher` (not imported as
part of the package, so the child needs only numpy and pytetwild). It reads the
surface and settings from ``INPUT.npz``, writes ``vertices``, ``tets`` and
``repeatable`` to ``OUTPUT.npz`` and exits 0. The mesher imports
:func:`tetrahedralize` from here too, for the rare run in its own process.

It must never outlive the process that started it: on Linux it asks the kernel
for SIGKILL when its parent dies (``PR_SET_PDEATHSIG``), which covers a parent
killed by SIGKILL too, and it exits at once if the parent is already gone.
Elsewhere the parent's own clean-up (kill the child in a ``finally``) is what
stops it. (Linux sends that signal when the parent *thread* that started the
child ends; the mesher waits for the child on that very thread, so it cannot
end first.)

Repeatable meshes
    fTetWild shuffles the input triangles before it inserts them, with a
    generator seeded from ``std::random_device`` (``sort_input_faces`` in its
    ``TriangleInsertion.cpp``), so two runs on the same surface give
    different meshes: 21,946 and 21,556 tets on the 50 mm torus. pytetwild
    passes neither a seed nor fTetWild's ``not_sort_input``.
    :func:`fix_random_device` makes that device give a constant inside
    pytetwild's extension only: on Linux (x86-64 and arm64) it points the
    extension's own import slot for ``std::random_device::_M_getval`` (its
    global offset table entry, found in the file's relocations) at a
    function that returns :data:`SEED`. Nothing else in the process is
    touched, and where the slot is not found (another platform, a pytetwild
    built differently) the mesh is made as before and reported as not
    repeatable. fTetWild's other generator (``floatTetWild::Random``, an
    ``mt19937`` seeded with 42 once per process) repeats in a fresh process,
    which each meshing in this child is; a second meshing in the same
    process differs, so only a process's first one counts as repeatable.
    The mesh also depends on fTetWild's thread count (pytetwild's default
    is every core): with the seed fixed, a 20 mm torus gives one mesh on 1
    and 2 threads, another on 4 and another on 8, each repeatable. So the
    count is fixed, at one (:data:`THREADS`): the same mesh on any machine,
    and none of the races of its parallel loops (TBB concurrent vectors
    filled in the threads' order, a shared counter). The price, from
    per-thread CPU times on a 2-core machine: about 14.6 s instead of
    11.6 s for the 50 mm torus at the default settings, 8.4 s instead of
    6.7 s for the bunny.
"""

from __future__ import annotations

import ctypes
import os
import signal
import struct
import sys
from typing import Any

PR_SET_PDEATHSIG = 1

#: What ``std::random_device`` gives inside pytetwild's extension: the seed of fTetWild's triangle order.
SEED = 20260

#: fTetWild's threads: one, so that the order of its parallel loops' results is fixed.
THREADS = 1

_GETVAL = "_ZNSt13random_device9_M_getvalEv"  # unsigned int std::random_device::_M_getval()
# The relocations that fill an import slot with a function's address: GLOB_DAT and JUMP_SLOT.
_SLOT_RELOCATIONS = {62: (6, 7), 183: (1025, 1026)}  # EM_X86_64, EM_AARCH64
_SHT_RELA = 4
_PT_LOAD = 1

# The replacement function; it must stay alive while the extension may call it.
_constant_device: Any = None


def die_with_parent(parent_pid: int) -> None:
    """Have the kernel kill this process when its parent goes (Linux); exit now if it has already gone."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before the request above took effect
        os._exit(1)


def _import_slots(data: bytes, symbol: str) -> tuple[list[int], int]:
    """Offsets (from the load address) of ``symbol``'s import slots in a little-endian 64-bit ELF file's data,
    and the virtual address of its first loadable segment."""
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        raise ValueError("not a little-endian 64-bit ELF file")
    machine = struct.unpack_from("<H", data, 0x12)[0]
    if machine not in _SLOT_RELOCATIONS:
        raise ValueError(f"ELF machine {machine} is not one whose relocations are known here")
    phoff, shoff = struct.unpack_from("<QQ", data, 0x20)
    phentsize, phnum, shentsize, shnum = struct.unpack_from("<HHHH", data, 0x36)
    loads = [struct.unpack_from("<IIQQ", data, phoff + i * phentsize) for i in range(phnum)]
    first_load = min(vaddr for kind, _, offset, vaddr in loads if kind == _PT_LOAD)
    # Section header: name, type, flags, address, offset, size, link, info, alignment, entry size.
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]
    wanted = symbol.encode()
    slots = []
    for _, kind, _, _, offset, size, link, _, _, _ in sections:
        if kind != _SHT_RELA:
            continue
        symbols, strings = sections[link][4], sections[sections[link][6]][4]
        for at in range(offset, offset + size - 23, 24):
            slot, info, _ = struct.unpack_from("<QQq", data, at)
            if info & 0xFFFFFFFF not in _SLOT_RELOCATIONS[machine]:
                continue
            name_at = strings + struct.unpack_from("<I", data, symbols + 24 * (info >> 32))[0]
            if data[name_at:data.index(b"\0", name_at)] == wanted:
                slots.append(slot)
    return slots, first_load


def _mappings() -> list[tuple[int, int, str, int, str]]:
    """This process's memory mappings: ``(start, end, permissions, file offset, path)``."""
    found = []
    with open("/proc/self/maps") as maps:
        for line in maps:
            fields = line.split(maxsplit=5)
            start, end = (int(value, 16) for value in fields[0].split("-"))
            found.append((start, end, fields[1], int(fields[2], 16), fields[5].strip() if len(fields) > 5 else ""))
    return found


def _load_start(library: str) -> int | None:
    """Where the start of ``library``'s file (its first loadable segment) is mapped in this process."""
    real = os.path.realpath(library)
    starts = [start for start, _, _, offset, path in _mappings() if offset == 0 and path and os.path.realpath(path) == real]
    return min(starts) if starts else None


def _write_pointer(address: int, value: int) -> None:
    """Write a pointer into this process's memory, lifting a read-only page's protection for the write."""
    regions = [permissions for start, end, permissions, _, _ in _mappings() if start <= address < end]
    if not regions:
        raise OSError(f"no mapping holds {address:#x}")
    writable = "w" in regions[0]
    libc = ctypes.CDLL(None, use_errno=True)
    libc.mprotect.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]
    page = os.sysconf("SC_PAGE_SIZE")
    start = address & ~(page - 1)
    length = address + 8 - start
    if not writable and libc.mprotect(start, length, 0x1 | 0x2) != 0:  # PROT_READ | PROT_WRITE
        raise OSError(ctypes.get_errno(), "mprotect refused to make the slot writable")
    ctypes.c_uint64.from_address(address).value = value
    if not writable:
        libc.mprotect(start, length, 0x1)


def fix_random_device(library: str, seed: int = SEED) -> bool:
    """Make ``std::random_device`` inside the loaded shared object ``library`` always give ``seed``.

    Returns True when every import slot of ``std::random_device::_M_getval``
    in ``library`` now calls a function returning ``seed``; False (and nothing
    changed) where that cannot be done: not Linux, not a 64-bit ELF file of a
    known machine, no such slot, or the library not loaded.
    """
    global _constant_device
    if not sys.platform.startswith("linux"):
        return False
    try:
        with open(library, "rb") as stream:
            slots, first_load = _import_slots(stream.read(), _GETVAL)
        start = _load_start(library)
    except (OSError, ValueError, IndexError, struct.error):
        return False
    if not slots or start is None:
        return False
    base = start - (first_load & ~(os.sysconf("SC_PAGE_SIZE") - 1))
    if _constant_device is None:
        # The extension calls it as a member function, unsigned int (random_device* this): one pointer argument.
        _constant_device = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_void_p)(lambda _device: seed & 0xFFFFFFFF)
    address = ctypes.cast(_constant_device, ctypes.c_void_p).value
    assert address is not None
    try:
        for slot in slots:
            _write_pointer(base + slot, address)
    except OSError:
        return False
    return True


_meshings_in_this_process = 0


def tetrahedralize(vertices: Any, faces: Any, *, edge_length_fac: float, stop_energy: float,
                   epsilon: float) -> tuple[Any, Any, bool]:
    """pytetwild's tetrahedralization with the triangle order's seed fixed and one thread.

    Returns
    -------
    vertices, tets : numpy.ndarray
        As pytetwild returns them.
    repeatable : bool
        True when the same input gives the same mesh, bit for bit, in any
        fresh process: the seed was fixed and this is the process's first
        meshing.
    """
    global _meshings_in_this_process
    import pytetwild
    from pytetwild import PyfTetWildWrapper

    fixed = fix_random_device(PyfTetWildWrapper.__file__)
    first = _meshings_in_this_process == 0
    _meshings_in_this_process += 1
    tet_vertices, tets = pytetwild.tetrahedralize(  # type: ignore[attr-defined]
        vertices, faces, edge_length_fac=edge_length_fac, stop_energy=stop_energy, epsilon=epsilon,
        num_threads=THREADS, quiet=True)
    return tet_vertices, tets, fixed and first


def main(argv: list[str]) -> int:
    parent_pid, source, target = int(argv[0]), argv[1], argv[2]
    die_with_parent(parent_pid)
    import numpy as np

    with np.load(source, allow_pickle=False) as inputs:
        vertices, faces = inputs["vertices"], inputs["faces"]
        edge_length_fac, stop_energy, epsilon = (float(inputs[k]) for k in ("edge_length_fac", "stop_energy", "epsilon"))
    tet_vertices, tets, repeatable = tetrahedralize(vertices, faces, edge_length_fac=edge_length_fac,
                                                    stop_energy=stop_energy, epsilon=epsilon)
    partial = target + ".part.npz"
    np.savez(partial, vertices=np.asarray(tet_vertices, dtype=np.float64), tets=np.asarray(tets, dtype=np.int32),
             repeatable=np.bool_(repeatable))
    os.replace(partial, target)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
