"""FMI: one FMU instance and the FMI 2.0 value rules (libcosim's ``cosim/fmi``).

* :mod:`.values` -- what a value given for a variable of each FMI type means (coercion, units, suggestions);
* :mod:`.model_description` -- an FMU's ``modelDescription.xml``, read safely;
* :mod:`.slave` -- :class:`~.slave.FmuSlave`, one instance driven through fmpy, and its FMI-call surface;
* :mod:`.probe` -- whether an FMU can be instantiated here, asked in a child process.
"""
