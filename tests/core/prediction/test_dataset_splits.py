"""The data set's seed protocol (core/prediction/dataset.split_of, config.py): training seeds
< 50000, validation 50000-99999, test >= 100000."""
import pytest

from stgat_hrl_ros.config import TEST_SEED_START, VALIDATION_SEED_START
from stgat_hrl_ros.core.prediction.dataset import split_of


def test_split_by_seed_range():
    assert (VALIDATION_SEED_START, TEST_SEED_START) == (50_000, 100_000)
    assert [split_of(s) for s in (0, 8, 9, 49_999)] == ["train"] * 4   # seed % 10 no longer decides
    assert [split_of(s) for s in (50_000, 50_009, 99_999)] == ["val"] * 3
    assert [split_of(s) for s in (100_000, 100_009, 200_000)] == ["test"] * 3
    with pytest.raises(ValueError):
        split_of(-1)
