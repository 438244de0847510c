"""Chip drivers for a Raspberry Pi build, over ``smbus2`` (I2C) and ``pyserial`` (UART).

Each driver implements a :mod:`mavfc.hal.base` source or output and reports a
:class:`mavfc.msgs.DeviceHealth`; :func:`mavfc.hal.pi.build_pi_hal` opens the ones a hardware
config names. The shared error policy is in :mod:`mavfc.drivers.base`.
"""
