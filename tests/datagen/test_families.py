"""Map families: deterministic, solvable, labelled like the paper's maps, mixable by config."""

from __future__ import annotations

import collections
import re
from pathlib import Path

import h5py
import numpy as np
import pytest

import datagen
from datagen.astar import passable_mask
from datagen.config import ConfigError, DatagenConfig
from datagen.families import FAMILY_NAMES, draw_map
from datagen.generate import generate, sample_spec
from datagen.sampling import make_sample


def _spec(**over: object) -> DatagenConfig:
    return DatagenConfig.from_dict({"num_maps": 40, "num_shards": 1, "progress": False, "workers": 1, **over})


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_family_is_a_pure_function_of_the_generator(family: str) -> None:
    spec = DatagenConfig().map_spec()
    a = draw_map(family, spec, np.random.default_rng(3))
    b = draw_map(family, spec, np.random.default_rng(3))
    c = draw_map(family, spec, np.random.default_rng(4))
    assert a.shape == (300, 300) and a.dtype == bool
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert 0.3 < a.mean() < 0.999  # some obstacles, mostly free


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_family_samples_are_solvable_and_labelled(family: str) -> None:
    spec = sample_spec(_spec(families={family: 1.0}))
    for index in range(3):
        s = make_sample(spec, seed=5, index=index)
        free = s["maps"].astype(bool)
        passable = passable_mask(free, spec.clearance)
        path = s["path"]
        assert FAMILY_NAMES[int(s["family"])] == family
        assert passable[path[:, 1], path[:, 0]].all()  # the A* path keeps the clearance
        assert tuple(path[0]) == tuple(s["start"]) and tuple(path[-1]) == tuple(s["goal"])
        pts = s["points"]
        assert free[pts[:, 1], pts[:, 0]].all()  # points lie in free space
        assert 0 < s["labels"].sum() < s["labels"].size


def test_structured_families_have_their_structure() -> None:
    """Thin walls are thin, mazes and rooms split the map into parts joined by narrow openings."""
    spec = DatagenConfig().map_spec()
    walls = [draw_map("thin_walls", spec, np.random.default_rng(k)) for k in range(10)]
    assert min(w.mean() for w in walls) > 0.85  # thin: little of the map is wall
    for name in ("maze", "rooms", "offices"):
        m = draw_map(name, spec, np.random.default_rng(1))
        # a straight line across the middle hits a wall in these families
        assert not m[150, :].all() or not m[:, 150].all()


def test_mix_is_drawn_by_weight_and_stored(tmp_path: Path) -> None:
    cfg = _spec(families={"random": 1.0, "maze": 1.0, "rooms": 2.0}, out_dir=str(tmp_path / "mix"))
    generate(cfg)
    with datagen.open_dataset(tmp_path / "mix") as ds:
        counts = collections.Counter(ds.sample(r).family for r in range(len(ds)))
        assert set(counts) == {"random", "maze", "rooms"}
        assert counts["rooms"] > counts["maze"] // 2
        codes = ds.load_split("train")["family"]
        assert codes.dtype == np.uint8 and set(np.unique(codes)) <= {0, 1, 5}


def test_paper_default_has_one_family_and_no_extra_draw() -> None:
    """With the paper's random family alone the family pick consumes no random numbers."""
    one = sample_spec(_spec())
    assert one.families == (("random", 1.0),)
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    assert one.pick_family(rng) == "random" and rng.bit_generator.state == state


def test_files_without_family_read_as_random(tmp_path: Path) -> None:
    out = tmp_path / "old"
    generate(_spec(out_dir=str(out), num_maps=6))
    shard = next(out.glob("shard-*.h5"))
    with h5py.File(shard, "a") as f:
        del f["family"]  # a file written before families existed
    with datagen.open_dataset(shard) as ds:
        assert ds.sample(0).family == "random"
        assert np.array_equal(ds.load_split("train")["family"], np.zeros(len(ds.indices("train")), np.uint8))
        assert ds.load_split("train", in_memory=False)["family"].shape == (len(ds.indices("train")),)


@pytest.mark.parametrize(
    ("families", "field"),
    [({"mazes": 1.0}, "families.mazes"), ({"random": -1.0}, "families.random"), ({"random": 0.0}, "families")],
)
def test_bad_family_config_names_the_field(families: dict[str, float], field: str) -> None:
    with pytest.raises(ConfigError, match=rf"^{re.escape(field)} "):  # the message starts with the field
        _spec(families=families)
