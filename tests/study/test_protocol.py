"""Protocols: the bundled YAMLs, validation errors that name file and field, hash stability."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from app.config import PROJECT_ROOT
from app.gaze.trial import TASKS
from app.study.knockout import new_knockout
from app.study.protocol import (
    VR_TASKS,
    Protocol,
    ProtocolError,
    bundled_protocols,
    load_protocol,
    parse_protocol,
    protocol_hash,
)

PROTOCOLS = PROJECT_ROOT / "study_protocols"
VR = PROTOCOLS / "vr_four_tasks.yaml"
EXO = PROTOCOLS / "exo_symbol_wall.yaml"


def _vr_data() -> dict:
    return yaml.safe_load(VR.read_text())


def _error(data: object, source: str = "vr_four_tasks.yaml") -> ProtocolError:
    with pytest.raises(ProtocolError) as info:
        parse_protocol(yaml.safe_dump(data), source)
    return info.value


def test_vr_protocol_matches_the_paper() -> None:
    p = load_protocol(VR)
    assert p.layer == "vr"
    assert p.controllers == ["quadrant", "vector", "mlp", "lstm"]
    assert [t.name for t in p.tasks] == [
        "linear_pursuit",
        "arc_pursuit",
        "rapid_search",
        "rapid_search_avoidance",
    ]
    for task in p.tasks:
        assert task.familiarization_s == 30 and not task.control_during_familiarization
        assert task.trial_s == 30 and task.trials_per_controller_presentation == 1
    assert (p.comparison.scheme, p.comparison.allow_no_preference, p.comparison.tie_policy) == (
        "knockout",
        True,
        "random_advance",
    )
    assert (p.scoring.source, p.scoring.normalization) == ("task_engine", "none")
    assert p.blinding.labels == ("A", "B")
    assert isinstance(p.randomization.seed, int)


def test_exo_protocol_matches_the_paper() -> None:
    p = load_protocol(EXO)
    assert p.layer == "exo"
    assert p.controllers == ["quadrant", "vector", "mlp"]
    (task,) = p.tasks
    assert (task.name, task.familiarization_s, task.trial_s) == ("symbol_wall", 300, 90)
    assert p.comparison.scheme == "knockout"
    # three controllers -> two comparisons
    assert len(new_knockout(p.controllers, p.randomization.seed).order) - 1 == 2
    assert (p.scoring.source, p.scoring.normalization, p.scoring.average_repeats) == ("entered", "l2", True)
    assert p.task("symbol_wall") is task
    with pytest.raises(KeyError):
        p.task("linear_pursuit")


def test_vr_task_names_match_the_recordings() -> None:
    assert VR_TASKS == TASKS


def test_bundled_protocols_load_and_skip_other_schemas(tmp_path: Path) -> None:
    names = [p.name for p in bundled_protocols(PROTOCOLS)]
    assert {"vr_four_tasks", "exo_symbol_wall"} <= set(names)
    for path in (VR, EXO):
        (tmp_path / path.name).write_text(path.read_text())
    (tmp_path / "screening.yaml").write_text("layer: sim\nthresholds: {mse: 0.1}\n")
    (tmp_path / "notes.txt").write_text("not a protocol")
    assert [p.name for p in bundled_protocols(tmp_path)] == ["exo_symbol_wall", "vr_four_tasks"]
    (tmp_path / "zz_copy.yml").write_text(VR.read_text())
    duplicate = r"zz_copy\.yml: name: 'vr_four_tasks' is already used by .*vr_four_tasks"
    with pytest.raises(ProtocolError, match=duplicate):
        bundled_protocols(tmp_path)


def test_round_trip_through_json_snapshot() -> None:
    for path in (VR, EXO):
        p = load_protocol(path)
        snapshot = p.model_dump(mode="json")
        again = Protocol.model_validate(snapshot)
        assert again == p and protocol_hash(again) == protocol_hash(p)
        assert Protocol.model_validate_json(p.model_dump_json()) == p


def test_hash_is_stable_across_key_order_whitespace_and_comments() -> None:
    p = load_protocol(VR)
    data = _vr_data()

    def reverse(obj: object) -> object:
        if isinstance(obj, dict):
            return {k: reverse(v) for k, v in reversed(list(obj.items()))}
        if isinstance(obj, list):
            return [reverse(v) for v in obj]
        return obj

    shuffled = yaml.safe_dump(reverse(data), sort_keys=False, default_flow_style=True, width=40)
    assert shuffled.index("randomization") < shuffled.index("name")
    assert protocol_hash(parse_protocol(shuffled)) == protocol_hash(p)
    # defaults written out, and 30 vs 30.0, hash the same
    data["blinding"] = {"labels": ["A", "B"], "experimenter_blinded": False}
    data["tasks"][0]["trial_s"] = 30.0
    assert protocol_hash(parse_protocol(yaml.safe_dump(data))) == protocol_hash(p)
    assert len(protocol_hash(p)) == 64 and int(protocol_hash(p), 16) >= 0


def test_hash_changes_with_meaning() -> None:
    data = _vr_data()
    base = protocol_hash(parse_protocol(yaml.safe_dump(data)))
    data["tasks"][1]["trial_s"] = 31
    assert protocol_hash(parse_protocol(yaml.safe_dump(data))) != base
    data = _vr_data()
    data["controllers"] = ["vector", "quadrant", "mlp", "lstm"]  # pool order is part of the protocol
    assert protocol_hash(parse_protocol(yaml.safe_dump(data))) != base


def test_missing_field_names_file_and_path() -> None:
    data = _vr_data()
    del data["comparison"]["scheme"]
    assert str(_error(data)) == "vr_four_tasks.yaml: comparison.scheme: Field required"
    data = _vr_data()
    del data["randomization"]
    assert "vr_four_tasks.yaml: randomization: Field required" in str(_error(data))


def test_wrong_type_and_range() -> None:
    data = _vr_data()
    data["tasks"][0]["trial_s"] = 0
    assert str(_error(data)) == "vr_four_tasks.yaml: tasks.0.trial_s: Input should be greater than 0"
    data = _vr_data()
    data["tasks"][2]["familiarization_s"] = "half a minute"
    assert "tasks.2.familiarization_s: Input should be a valid number" in str(_error(data))
    data = _vr_data()
    data["randomization"]["seed"] = 1.5
    assert "randomization.seed:" in str(_error(data))
    data = _vr_data()
    data["layer"] = "sim"
    assert "layer: Input should be 'vr' or 'exo'" in str(_error(data))
    data = _vr_data()
    data["scoring"]["normalization"] = "z"
    assert "scoring.normalization:" in str(_error(data))


def test_several_problems_are_all_reported() -> None:
    data = _vr_data()
    data["tasks"][0]["trial_s"] = -1
    data["title"] = ""
    err = _error(data)
    assert len(err.problems) == 2
    assert str(err).count("vr_four_tasks.yaml: ") == 2


def test_unknown_task_for_layer() -> None:
    data = _vr_data()
    data["tasks"][1]["name"] = "symbol_wall"
    message = str(_error(data))
    assert message.startswith("vr_four_tasks.yaml: tasks.1.name: 'symbol_wall' is not a vr task")
    exo = yaml.safe_load(EXO.read_text())
    exo["tasks"][0]["name"] = "linear_pursuit"
    assert "exo.yaml: tasks.0.name: 'linear_pursuit' is not a exo task" in str(_error(exo, "exo.yaml"))


def test_duplicates_rejected() -> None:
    data = _vr_data()
    data["controllers"] = ["quadrant", "mlp", "mlp"]
    assert "controllers: controllers must be distinct; repeated: ['mlp']" in str(_error(data))
    data = _vr_data()
    data["controllers"] = ["quadrant"]
    assert "controllers: List should have at least 2 items" in str(_error(data))
    data = _vr_data()
    data["tasks"][1] = dict(data["tasks"][0])
    assert "tasks: task names must be distinct" in str(_error(data))
    data = _vr_data()
    data["blinding"]["labels"] = ["A", "A"]
    assert "blinding.labels: labels must differ" in str(_error(data))


def test_labels_must_not_name_a_controller() -> None:
    data = _vr_data()
    data["blinding"]["labels"] = ["A", "MLP"]
    assert "blinding.labels.1: label 'MLP' names a controller" in str(_error(data))


def test_unknown_keys_rejected() -> None:
    data = _vr_data()
    data["tasks"][0]["trail_s"] = 30
    assert "tasks.0.trail_s: Extra inputs are not permitted" in str(_error(data))


def test_yaml_syntax_error_names_file_and_line(tmp_path: Path) -> None:
    lines = VR.read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("controllers:"))
    lines[at] = "controllers: [quadrant, vector, mlp, lstm"
    path = tmp_path / "broken.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ProtocolError) as info:
        load_protocol(path)
    message = str(info.value)
    assert message.startswith(f"{path}: line ")
    assert info.value.line is not None and info.value.line > at
    assert f"started at line {at + 1}" in message


def test_duplicate_yaml_keys_rejected() -> None:
    text = VR.read_text().replace("version: 1 ", "version: 1\nversion: 2 ", 1)
    with pytest.raises(ProtocolError, match=r"x\.yaml: line \d+, column 1: found duplicate key 'version'"):
        parse_protocol(text, "x.yaml")


@pytest.mark.parametrize("text", ["", "- a\n- b\n", "just a string"])
def test_not_a_mapping(text: str) -> None:
    with pytest.raises(ProtocolError, match="<string>: expected a mapping"):
        parse_protocol(text)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ProtocolError, match="nope.yaml: cannot read protocol"):
        load_protocol(tmp_path / "nope.yaml")


def test_protocol_error_is_a_value_error() -> None:
    assert issubclass(ProtocolError, ValueError)
