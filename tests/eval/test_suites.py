"""Suites: the paper's protocol sizes, test-split seeds, supersets, name errors."""

from __future__ import annotations

import pytest

from ssw.eval.suites import (
    CROWD_SCENARIOS,
    CROWD_SIZES,
    SUITES,
    custom_suite,
    episode_specs,
    get_suite,
    parse_list,
    resize,
)
from ssw.seeding import seed_split, split_seed


def test_paper_sized_suites_match_the_paper():
    assert get_suite("mapless").episodes == 10
    crowd = get_suite("crowd")
    assert len(crowd.groups) == len(CROWD_SCENARIOS) * len(CROWD_SIZES) == 12
    assert all(g.episodes == 10 for g in crowd.groups)
    assert {(g.scenario, g.size) for g in crowd.groups} == {
        (s, n) for s in ("crossing", "towards", "ahead", "random") for n in (4, 8, 12)
    }
    assert {g.cfg_dict()["n_pedestrians"] for g in crowd.groups} == {4, 8, 12}
    assert get_suite("mapless").groups[0].cfg_dict() == {"fixed_target": True}
    assert get_suite("combined").episodes == 10
    assert get_suite("mapless-large").episodes >= 200


def test_seeds_are_test_split_unique_and_large_suites_extend_small_ones():
    all_seeds = []
    for name in ("mapless", "crowd", "combined"):
        specs = episode_specs(get_suite(name))
        all_seeds += [s.seed for s in specs]
        big = {(s.group, s.index): s.seed for s in episode_specs(get_suite(f"{name}-large"))}
        assert all(big[(s.group, s.index)] == s.seed for s in specs)
    assert len(set(all_seeds)) == len(all_seeds)
    assert {seed_split(s) for s in all_seeds} == {"test"}


def test_validation_suites_mirror_the_large_ones_on_unused_val_seeds():
    for name in ("mapless", "crowd", "combined"):
        val, large = get_suite(f"{name}-val"), get_suite(f"{name}-large")
        assert [(g.name, g.cfg) for g in val.groups] == [(g.name, g.cfg) for g in large.groups]
        seeds = [s.seed for s in episode_specs(val)]
        assert {seed_split(s) for s in seeds} == {"val"} and len(set(seeds)) == len(seeds)
        # clear of the trainer's periodic evaluation (val indices 0, 1, ...)
        assert min(seeds) >= split_seed("val", 1_000_000)
        assert val.crowd == large.crowd
    assert get_suite("mapless-val").episodes == 100
    assert get_suite("crowd-val").episodes == 300
    assert episode_specs(resize(get_suite("crowd-val"), 1))[0].seed == (
        episode_specs(get_suite("crowd-val"))[0].seed
    )


def test_resize_keeps_the_first_scenes():
    small = episode_specs(resize(get_suite("crowd"), 2))
    assert len(small) == 24
    full = {(s.group, s.index): s for s in episode_specs(get_suite("crowd"))}
    assert all(full[(s.group, s.index)] == s for s in small)
    with pytest.raises(ValueError):
        resize(get_suite("crowd"), 0)


def test_cadrl_runs_on_crowd_suites_only():
    assert get_suite("crowd").applies_to("cadrl")
    assert get_suite("crowd-large").applies_to("cadrl")
    assert not get_suite("mapless").applies_to("cadrl")
    assert not get_suite("combined").applies_to("cadrl")
    assert get_suite("mapless").applies_to("greedy")


def test_unknown_suite_lists_the_valid_ones():
    with pytest.raises(ValueError) as e:
        get_suite("nope")
    msg = str(e.value)
    assert "\n" not in msg
    assert all(name in msg for name in SUITES)


def test_custom_suite_and_list_parsing():
    s = custom_suite("tiny", "crowd", {"n_pedestrians": 4}, 3, seed_base=7)
    specs = episode_specs(s)
    assert [sp.index for sp in specs] == [0, 1, 2]
    assert specs[0].cfg_dict() == {"n_pedestrians": 4}
    assert parse_list(["a,b", " c ,"]) == ["a", "b", "c"]
    assert parse_list(None) == []


def test_crowd12_large_extends_crowd_large_size_12_rows_to_200_each():
    big = get_suite("crowd12-large")
    assert [(g.scenario, g.size, g.episodes) for g in big.groups] == [
        (s, 12, 200) for s in CROWD_SCENARIOS
    ]
    assert big.crowd and big.episodes == 800
    specs = episode_specs(big)
    assert len({s.seed for s in specs}) == 800 and {seed_split(s.seed) for s in specs} == {"test"}
    # crowd-large's size-12 scenes are its first 50 per row: one run extends the other
    by_key = {(s.group, s.index): s for s in specs}
    small12 = [s for s in episode_specs(get_suite("crowd-large")) if s.group.endswith("-12")]
    assert len(small12) == 200
    for s in small12:
        b = by_key[(s.group, s.index)]
        assert (b.seed, b.cfg, b.generator) == (s.seed, s.cfg, s.generator)
