#!/usr/bin/env python3
"""Call libsmc from Python through ctypes (Debian python3 only, no extra packages).

    python3 examples/ctypes_run.py [path/to/libsmc.so] [CONFIG]

Creates an actuator from CONFIG, sweeps the wire count 1..3, runs each and
prints the max and settled deflection, then the gradient of the max
deflection with respect to the strip thickness and the rubbery SMP modulus.
"""
import ctypes
import sys

LIB = sys.argv[1] if len(sys.argv) > 1 else "build/libsmc.so"
CONFIG = sys.argv[2] if len(sys.argv) > 2 else "configs/paper.ini"


class Error(ctypes.Structure):
    """struct smc_error of smc/common.h."""
    _fields_ = [("code", ctypes.c_int), ("msg", ctypes.c_char * 1024)]


smc = ctypes.CDLL(LIB)
P = ctypes.c_void_p
# GSL's default error handler aborts the process, Python included
# (smc/common.h): off, as in every host.  dlsym on libsmc's handle finds it in
# libgsl, which libsmc links.
smc.gsl_set_error_handler_off.restype = P
smc.gsl_set_error_handler_off()
smc.smc_actuator_alloc_file.argtypes = [ctypes.c_char_p, ctypes.POINTER(P), ctypes.POINTER(Error)]
smc.smc_actuator_free.argtypes = [P]
smc.smc_actuator_set.argtypes = [P, ctypes.c_char_p, ctypes.c_double, ctypes.POINTER(Error)]
smc.smc_actuator_run.argtypes = [P, ctypes.POINTER(Error)]
smc.smc_actuator_metric.argtypes = [P, ctypes.c_char_p, ctypes.POINTER(ctypes.c_double), ctypes.POINTER(Error)]
smc.smc_actuator_samples.argtypes = [P]
smc.smc_actuator_samples.restype = ctypes.c_size_t
smc.smc_actuator_series.argtypes = [P, ctypes.c_char_p, ctypes.POINTER(ctypes.c_double), ctypes.c_size_t,
                                    ctypes.POINTER(Error)]
smc.smc_actuator_gradient.argtypes = [P, ctypes.c_char_p, ctypes.POINTER(ctypes.c_char_p), ctypes.c_size_t,
                                      ctypes.c_double, ctypes.c_int, ctypes.POINTER(ctypes.c_double),
                                      ctypes.POINTER(Error)]


def check(rc, err):
    if rc != 0:
        raise RuntimeError("smc error %d: %s" % (rc, err.msg.decode()))


def metric(act, name, err):
    v = ctypes.c_double()
    check(smc.smc_actuator_metric(act, name.encode(), ctypes.byref(v), ctypes.byref(err)), err)
    return v.value


def main():
    err = Error()
    act = P()
    check(smc.smc_actuator_alloc_file(CONFIG.encode(), ctypes.byref(act), ctypes.byref(err)), err)
    try:
        print("wire_count,max_deflection_mm,settled_deflection_mm,samples,final_time_s")
        for wires in (1, 2, 3):
            check(smc.smc_actuator_set(act, b"sma.wire_count", wires, ctypes.byref(err)), err)
            check(smc.smc_actuator_run(act, ctypes.byref(err)), err)
            n = smc.smc_actuator_samples(act)
            t = (ctypes.c_double * n)()
            check(smc.smc_actuator_series(act, b"time_s", t, n, ctypes.byref(err)), err)
            print("%d,%.6f,%.6f,%d,%g" % (wires, metric(act, "max_deflection_mm", err),
                                          metric(act, "settled_deflection_mm", err), n, t[n - 1]))
        check(smc.smc_actuator_set(act, b"sma.wire_count", 1, ctypes.byref(err)), err)
        keys = (ctypes.c_char_p * 2)(b"geometry.thickness_mm", b"smp.E_r_MPa")
        grad = (ctypes.c_double * 2)()
        check(smc.smc_actuator_gradient(act, b"max_deflection_mm", keys, 2, 0.0, 2, grad, ctypes.byref(err)), err)
        print("d max_deflection_mm / d geometry.thickness_mm = %.6g mm/mm" % grad[0])
        print("d max_deflection_mm / d smp.E_r_MPa = %.6g mm/MPa" % grad[1])
    finally:
        smc.smc_actuator_free(act)


if __name__ == "__main__":
    main()
