import pyarrow as pa
import pytest

from pipeline.release.index import INDEX_SCHEMA, passthrough_types, release_row, typed_index
from schemas.release import ReleaseRow


def _row(**over):
    row = dict(seq_id="grab/a", source="grab", subject="s1", object="mug", gender="male", body_model="smplx",
               fps=30.0, n_frames=45, frame_start=0, frame_stop=45, origin="mocap", parent_id=None,
               text=["a person drinks"], action="Drink", file="/home/me/grab/a.npz",
               **{f"split_{t}": "train" for t in ("t2i", "a2i", "o2h", "h2o", "p2f")})
    return {**row, **over}


def test_fixed_columns_are_the_release_row_model():
    assert set(ReleaseRow.model_fields) == set(INDEX_SCHEMA.names)


def test_release_row_adds_keys_and_duration_and_drops_the_local_path():
    row = release_row(_row(), "mug", "grab.s1", keep=set())
    assert (row["object"], row["object_name"], row["subject"], row["subject_name"]) == ("mug", "mug", "grab.s1", "s1")
    assert row["duration_s"] == 1.5 and row["text_simplified"] == [] and "file" not in row
    assert release_row(_row(text=None, action=None), "mug", "s1", keep=set())["text"] == []
    no_parent = {k: v for k, v in _row().items() if k != "parent_id"}  # stages before augment have no such column
    assert release_row(no_parent, "mug", "s1", keep=set())["parent_id"] is None


@pytest.mark.parametrize("over, field", [({"split_o2h": "holdout"}, "split_o2h"),
                                        ({"origin": "augmented"}, "parent_id"),
                                        ({"action": 3}, "action"), ({"gender": "m"}, "gender")])
def test_a_bad_row_names_its_field(over, field):
    with pytest.raises(ValueError, match=field):
        release_row(_row(**over), "mug", "s1", keep=set())


def test_columns_whose_types_differ_between_sources_are_dropped_with_the_reason():
    a = pa.schema([("seq_id", pa.string()), ("tilt_deg", pa.float64()), ("date", pa.int64())])
    b = pa.schema([("seq_id", pa.string()), ("tilt_deg", pa.int64()), ("date", pa.string())])
    types, dropped = passthrough_types({"behave": a, "intercap": b})
    assert types == {"tilt_deg": pa.float64()}
    assert "date" in dropped and "behave" in dropped["date"] and "file" in dropped


def test_typed_index_casts_an_all_empty_text_column_to_strings():
    row = release_row(_row(text=[]), "mug", "s1", keep=set())
    table = typed_index(pa.Table.from_pylist([row]), {})
    assert table.schema.field("text").type == pa.list_(pa.string())
    assert table.column_names[: len(INDEX_SCHEMA)] == INDEX_SCHEMA.names
