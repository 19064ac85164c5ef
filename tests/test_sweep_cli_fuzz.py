"""Generated bad sweep command lines: each exits with status 2 and one error line naming the flag
(or the field), prints no traceback and leaves no results folder. Only parsing and cell
validation run: train_cells is replaced by a failure, so a value that slipped through fails
the test instead of training."""

from __future__ import annotations

import uuid

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from envs.config import MAX_EPISODE_LENGTH, MAX_SEED, max_trees
from experiments.sweeps import cli as sweep, grid as g, programs

BASE = ["--preset", "literal", "--seeds", "0", "--updates", "2", "--chunk", "1", "--jobs", "1"]
INT32_MAX = 2**31 - 1

# Never a number, no leading '-' (argparse would read an option) and no tuple syntax.
junk = st.text(alphabet="abcxyz!@#%^&*?~ .", min_size=1, max_size=8)
non_finite = st.sampled_from(["nan", "inf", "-inf", "NaN", "Infinity", "1e39", "-1e300"])
not_positive = st.floats(max_value=0.0, allow_nan=False, allow_infinity=False).map(repr)
over_int32 = st.integers(INT32_MAX + 1, 2**70).map(str)


def count(low):
    """Bad values of an integer flag whose smallest valid value is `low`."""
    return st.integers(max_value=low - 1).map(str) | over_int32 | junk | non_finite | st.just("1.5")


def field(name, values):
    return values.map(lambda v: f"{name}={v}")


BAD = st.one_of(
    st.tuples(st.just("--seeds"), st.integers(max_value=-1).map(str) | st.integers(MAX_SEED + 1, 2**80).map(str)
              | junk | non_finite | st.just("5-2") | st.just("0-200000") | st.just("1,1")),
    *(st.tuples(st.just(flag), count(1)) for flag in ("--updates", "--chunk", "--jobs")),
    st.tuples(st.just("--eval-episodes"), count(0)),
    st.tuples(st.just("--sigmas"), not_positive | non_finite | junk),
    st.tuples(st.just("--algo"), st.one_of(
        field("learning_rate", not_positive | non_finite | junk),
        field("gamma", st.floats(1.0, 1e30).map(repr) | not_positive | non_finite),
        field("hidden_sizes", st.integers(max_value=0).map(str) | over_int32),
        field("episodes_per_update", count(1)),
        field("no_such_field", st.just("1")))),
    st.tuples(st.just("--env"), st.one_of(
        field("episode_length", count(1) | st.integers(MAX_EPISODE_LENGTH + 1, INT32_MAX).map(str)),
        field("n_trees", st.integers(max_trees(100.0) + 1, 2**40).map(str) | st.integers(max_value=-1).map(str)),
        field("terrain_seed", st.integers(MAX_SEED + 1, 2**80).map(str)),
        field("start_yaw", non_finite.filter(lambda v: v.lower() != "none")),
        field("max_speed", not_positive | non_finite | junk))),
)


@settings(max_examples=60, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(bad=BAD)
def test_bad_arguments_exit_2_with_one_line_and_no_folder(bad, tmp_path, capsys, monkeypatch):
    def trained(*args, **kwargs):
        raise AssertionError(f"{bad} was accepted: training started")

    monkeypatch.setattr(programs, "train_cells", trained)
    flag, value = bad
    out = tmp_path / uuid.uuid4().hex
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        sweep.main([*BASE, f"{flag}={value}", "--out", str(out)])
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if ": error: " in line]
    assert e.value.code == 2, err
    assert "Traceback" not in err and len(errors) == 1 and err.splitlines()[-1] == errors[0], err
    named = value.partition("=")[0] if flag in ("--algo", "--env") else flag
    assert named in errors[0], (bad, errors[0])
    assert not out.exists()


def test_the_fuzzed_base_command_is_valid_and_an_out_file_is_refused(tmp_path, capsys):
    """BASE alone validates (so each fuzzed failure is its bad value's); an --out or --checkpoints
    that is an existing file is refused before anything runs."""
    assert sweep.prepare([*BASE, "--out", str(tmp_path / "new")]).out == str(tmp_path / "new")
    (tmp_path / "file").write_text("")
    for option in ("--out", "--checkpoints"):
        with pytest.raises(SystemExit) as e:
            sweep.prepare([*BASE, option, str(tmp_path / "file")])
        assert e.value.code == 2 and f"{option} '{tmp_path / 'file'}' exists and is not a folder" in capsys.readouterr().err
    assert g.MAX_SEED == MAX_SEED  # the CLI's and the env's seed bounds are the same PRNG fact
