"""An emulated I2C bus with the ``smbus2.SMBus`` interface, for the drivers in :mod:`mavfc.drivers`.

Why the whole smbus2 surface and not a driver-shaped shortcut: a driver may use any mix of
``read_i2c_block_data``, ``write_byte_data`` and ``i2c_rdwr``; the emulator must answer each the
way the kernel and the chip would, or the test proves nothing about the driver on a real bus.

Chips implement :class:`Chip`: a register file addressed by a register pointer. A write of
``[reg, d0, d1, ...]`` sets the pointer to ``reg`` and writes the data with auto-increment; a read
returns bytes from the pointer on (what every chip here does; a chip may override the increment
rule, e.g. the MPU-6050's FIFO_R_W register, which does not increment).

Faults, as a real bus shows them: an absent address raises ``OSError(ENXIO)`` (what the i2c-dev
driver reports for a NACK on the address); :meth:`EmulatedI2CBus.inject_errors` makes the next N
transactions to an address raise ``OSError(EREMOTEIO)``, the error a glitching cable gives.
"""

from __future__ import annotations

import errno
from collections.abc import Sequence
from typing import Any, Protocol

I2C_M_RD = 0x0001  # smbus2 / linux i2c.h: the message is a read


class Chip(Protocol):
    def read(self, reg: int, n: int) -> bytes:
        """``n`` bytes from register ``reg`` on (with the chip's own auto-increment rule)."""
        ...

    def write(self, reg: int, data: bytes) -> None:
        """Bytes written to register ``reg`` on."""
        ...


class EmulatedI2CBus:
    """Drop-in for ``smbus2.SMBus(bus)`` with chips attached by address."""

    def __init__(self, bus: int = 1) -> None:
        self.bus = bus
        self.chips: dict[int, Chip] = {}
        self._pointer: dict[int, int] = {}
        self._errors_left: dict[int, int] = {}
        self.transactions = 0  # every transfer (one per smbus call, one per i2c_rdwr message)
        self.bytes_moved = 0
        self.closed = False

    # ------------------------------------------------------------------ set-up and faults
    def attach(self, address: int, chip: Chip) -> None:
        self.chips[address] = chip
        self._pointer[address] = 0

    def detach(self, address: int) -> None:
        self.chips.pop(address, None)

    def inject_errors(self, address: int, count: int) -> None:
        """The next ``count`` transactions to ``address`` fail with EREMOTEIO."""
        self._errors_left[address] = self._errors_left.get(address, 0) + count

    def _chip(self, address: int) -> Chip:
        if self.closed:
            raise OSError(errno.EBADF, "I2C bus closed")
        self.transactions += 1
        left = self._errors_left.get(address, 0)
        if left > 0:
            self._errors_left[address] = left - 1
            raise OSError(errno.EREMOTEIO, f"Remote I/O error (injected, address 0x{address:02x})")
        chip = self.chips.get(address)
        if chip is None:
            raise OSError(errno.ENXIO, f"No such device or address 0x{address:02x}")
        return chip

    def _read(self, address: int, chip: Chip, n: int) -> bytes:
        data = bytes(chip.read(self._pointer[address], n))
        if len(data) != n:
            raise AssertionError(f"emulated chip at 0x{address:02x} returned {len(data)} bytes, asked {n}")
        self.bytes_moved += n
        return data

    def _write(self, address: int, chip: Chip, data: bytes) -> None:
        if not data:
            return
        self._pointer[address] = data[0]
        if len(data) > 1:
            chip.write(data[0], bytes(data[1:]))
        self.bytes_moved += len(data)

    # ------------------------------------------------------------------ smbus2.SMBus surface
    def read_byte(self, i2c_addr: int, force: bool | None = None) -> int:
        chip = self._chip(i2c_addr)
        return self._read(i2c_addr, chip, 1)[0]

    def write_byte(self, i2c_addr: int, value: int, force: bool | None = None) -> None:
        chip = self._chip(i2c_addr)
        self._write(i2c_addr, chip, bytes([value & 0xFF]))

    def read_byte_data(self, i2c_addr: int, register: int, force: bool | None = None) -> int:
        chip = self._chip(i2c_addr)
        self._pointer[i2c_addr] = register
        return self._read(i2c_addr, chip, 1)[0]

    def write_byte_data(self, i2c_addr: int, register: int, value: int, force: bool | None = None) -> None:
        chip = self._chip(i2c_addr)
        self._write(i2c_addr, chip, bytes([register & 0xFF, value & 0xFF]))

    def read_word_data(self, i2c_addr: int, register: int, force: bool | None = None) -> int:
        """SMBus word: little-endian, as the SMBus spec (and the kernel) define it."""
        chip = self._chip(i2c_addr)
        self._pointer[i2c_addr] = register
        lo, hi = self._read(i2c_addr, chip, 2)
        return lo | (hi << 8)

    def write_word_data(self, i2c_addr: int, register: int, value: int, force: bool | None = None) -> None:
        chip = self._chip(i2c_addr)
        self._write(i2c_addr, chip, bytes([register & 0xFF, value & 0xFF, (value >> 8) & 0xFF]))

    def read_i2c_block_data(self, i2c_addr: int, register: int, length: int, force: bool | None = None) -> list[int]:
        if not 0 < length <= 32:
            raise ValueError("Desired block length over 32 bytes")  # smbus2's own limit and message
        chip = self._chip(i2c_addr)
        self._pointer[i2c_addr] = register
        return list(self._read(i2c_addr, chip, length))

    def write_i2c_block_data(self, i2c_addr: int, register: int, data: Sequence[int],
                             force: bool | None = None) -> None:
        if len(data) > 32:
            raise ValueError("Data length cannot exceed 32 bytes")
        chip = self._chip(i2c_addr)
        self._write(i2c_addr, chip, bytes([register & 0xFF, *(d & 0xFF for d in data)]))

    def i2c_rdwr(self, *i2c_msgs: Any) -> None:
        """Combined transfer: typically ``write(addr, [reg])`` then ``read(addr, n)`` with a repeated
        start. Read messages are filled in place, as the kernel fills them."""
        for msg in i2c_msgs:
            chip = self._chip(msg.addr)
            if msg.flags & I2C_M_RD:
                data = self._read(msg.addr, chip, msg.len)
                for i, b in enumerate(data):
                    msg.buf[i] = bytes([b])
            else:
                self._write(msg.addr, chip, bytes(msg))

    def close(self) -> None:
        self.closed = True

    def __enter__(self) -> EmulatedI2CBus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class RegisterFile:
    """A plain 256-byte register file with auto-increment: a base for chip emulators, which
    override :meth:`on_read` / :meth:`on_write` for registers with side effects."""

    def __init__(self) -> None:
        self.regs = bytearray(256)
        self.writes: list[tuple[int, int]] = []  # (register, value), in order: tests check sequences

    def on_read(self, reg: int) -> int:
        return self.regs[reg]

    def on_write(self, reg: int, value: int) -> None:
        self.regs[reg] = value

    def read(self, reg: int, n: int) -> bytes:
        return bytes(self.on_read((reg + i) & 0xFF) for i in range(n))

    def write(self, reg: int, data: bytes) -> None:
        for i, v in enumerate(data):
            r = (reg + i) & 0xFF
            self.writes.append((r, v))
            self.on_write(r, v)
