# C types for servo.py, which Cython reads beside the source when the FMU build compiles it
# (components/build_fmus.py, PXD_TYPED_CORES). servo.py itself stays plain, unannotated Python:
# a host without the extension imports it unchanged, and both compute the same doubles.
#
# Every attribute and argument typed double here holds a Python float in servo.py; the public
# ones are those the slave scripts, the controllers and the tests read or set.

cdef class ServoBank:
    cdef public object params
    cdef double _gain, _deadband, _duty_limit, _period, _tolerance
    cdef double _remap_in, _remap_out, _remap_slope, _rate_slope, _rate_offset
    cdef double _command_limit, _travel, _t_first
    cdef public Py_ssize_t channels, updates
    cdef public list commands, angles, duties
    cdef list _rates
    cdef public object time

    cpdef double raw_duty(self, double error)
    cpdef double remap(self, double duty)
    cpdef double rate(self, double duty)
    cpdef double saturate_command(self, double command)
    cdef void _update_duties(self)
    cdef void _advance(self, double dt)
