"""Studies: diagnostics and one-off experiments, outside the installed package.

Each module here measures something about the product (timings, prediction errors, crowd
statistics, foresight bounds) and is run from a clone, ``python -m studies.<name> ...``. Studies
may import the product (``plugin``, ``bench``, ``datagen``, ``model``); nothing in the product imports
a study (``tests/test_layers.py``), and studies use the product's public slots, never private
attributes. Their records and figures live under ``docs/results/``.
"""
