"""The vehicle app: what turns the flight stack into a vehicle that boots, keeps its parameters
and missions, reboots on request and shuts down safely. ``mavfc run`` (the Pi, or the Pi code path
against chip emulators) and ``mavfc sil`` (the built-in simulator's HAL) are both this app with a
different HAL; the simulator contributes nothing a real vehicle needs.

* :mod:`mavfc.app.vehicle`: :class:`VehicleApp` (boot, parameter file, mission store, reboot,
  shutdown);
* :mod:`mavfc.app.runner`: pacing on the monotonic clock (hardware) or a lockstep clock
  (simulator, emulators), signals, and the guaranteed safe exit;
* :mod:`mavfc.app.config`: the ``mavfc run --config FILE.toml`` file;
* :mod:`mavfc.app.run`: ``mavfc run`` itself.
"""
