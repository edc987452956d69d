"""Data stage of NAMR-RRT: random maps, A* paths, labelled point clouds, sharded HDF5.

Reader API (stable, used by ``model``)::

    ds = datagen.open_dataset("data/dataset")   # dir, dataset.h5 or a shard file
    ds.indices("train"); ds.sample(i); ds.load_split("train", in_memory=True); ds.close()

Generation: ``python -m datagen`` (``datagen.generate.generate(cfg)``), A* in :mod:`datagen.astar`.
"""

from datagen.reader import Dataset, DatasetError, LazyRows, Sample, open_dataset

__all__ = ["Dataset", "DatasetError", "LazyRows", "Sample", "open_dataset"]
