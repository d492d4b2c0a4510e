"""Observer: what happens to the values recorded at every base step (libcosim's ``cosim/observer``).

* :mod:`.observers` -- the observer interface, CSV text (in C: ``csv_text.c``) and in-memory recording;
* :mod:`.result_formats` -- ``results.csv``, ``results.parquet``, ``results.mat``;
* :mod:`.matv4` -- MAT v4 files in OpenModelica's and Dymola's layout;
* :mod:`.recording` -- what a run records (format, interval, columns), checked before anything runs;
* :mod:`.progress` -- progress of a run or a campaign on standard error.
"""
