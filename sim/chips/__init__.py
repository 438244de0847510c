"""Register-level emulators of the chips a Pi build carries (MPU-6050, PCA9685, BMP280, QMC5883L,
HMC5883L, a serial GPS), so the real drivers in :mod:`mavfc.drivers` run unchanged, issuing the
same I2C transactions, against the simulator's physics (``mavfc run --emulate``) and in tests."""
