import errno

import pytest
from smbus2 import i2c_msg

from sim.chips.i2c import EmulatedI2CBus, RegisterFile


def make_bus():
    bus = EmulatedI2CBus(1)
    chip = RegisterFile()
    chip.regs[0x3B:0x3F] = bytes([1, 2, 3, 4])
    bus.attach(0x68, chip)
    return bus, chip


def test_block_read_byte_write_and_rdwr_see_the_same_registers():
    bus, chip = make_bus()
    assert bus.read_i2c_block_data(0x68, 0x3B, 4) == [1, 2, 3, 4]
    bus.write_byte_data(0x68, 0x6B, 0x01)
    assert chip.regs[0x6B] == 1 and chip.writes == [(0x6B, 1)]
    w, r = i2c_msg.write(0x68, [0x3C]), i2c_msg.read(0x68, 2)
    bus.i2c_rdwr(w, r)
    assert list(r) == [2, 3]
    assert bus.read_word_data(0x68, 0x3B) == 0x0201  # SMBus words are little-endian


def test_absent_address_and_injected_errors_raise_oserror():
    bus, _ = make_bus()
    with pytest.raises(OSError) as e:
        bus.read_byte_data(0x77, 0xD0)
    assert e.value.errno == errno.ENXIO
    bus.inject_errors(0x68, 2)
    for _ in range(2):
        with pytest.raises(OSError) as e:
            bus.read_byte_data(0x68, 0x75)
        assert e.value.errno == errno.EREMOTEIO
    assert bus.read_byte_data(0x68, 0x3B) == 1
