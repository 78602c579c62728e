"""Studies: many runs of the pipeline, and what they conclude.

* ``paper``   the reference paper's §4, case by case, against its statements
              (``python -m sph_slepc paper``);
* ``series``  a run per snapshot of a sequence of particle files, one series file
              (``python -m sph_slepc series``);
* ``stress``  the stress suite: scale, conditioning, hostile sets and inputs, each probe against
              an independent reference (``python -m sph_slepc stress``).

May import every stage below it (``config``, ``pipeline``, ``output``, ``solve``, ``theory``,
``operator``, ``particles``, ``kernels``, ``arguments``); nothing imports a study.
"""
