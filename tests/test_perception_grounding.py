"""Grounders: the built-in network on rendered scenes, the shipped weights, and clear errors."""

import sys
import types

import pytest
import torch

from colf_mb.perception.camera import OnboardCameras
from colf_mb.perception.debug import make_scene, perceive_once, report
from colf_mb.perception.localize import LocalizeConfig
from colf_mb.perception.grounding import BUILTIN_WEIGHTS, MAP_SIZE, BuiltinGrounder, ClipSegGrounder, make_grounder


@pytest.fixture(scope="module")
def builtin():
    return BuiltinGrounder()


@pytest.mark.parametrize("text,face", [("Red box", "object"), ("Green cylinder", "goal")])
def test_builtin_grounder_finds_the_one_goal_targets_within_15_cm(builtin, text, face):
    env = make_scene("one_goal", seed=3, face=face, num_envs=3)
    res = perceive_once(env, text, builtin)
    truth = env.object_pose[:, :2] if face == "object" else env.goal_pos[:, 0]
    est = res["detection"].point[:, :2].view(3, 2, 2)
    err = (est - truth[:, None]).norm(dim=-1)
    assert res["detection"].found.all()
    assert err.max() < 0.15, f"errors {err.tolist()} m"


def test_builtin_mask_matches_the_renderers_box_mask(builtin):
    """IoU of the 'Red box' map (at 0.5) against the box's pixels from the shape index."""
    env = make_scene("one_goal", seed=1, face="object", num_envs=2)
    cams = OnboardCameras(env)
    frame = cams.render(shape_index=True)
    rgb = frame.rgb.flatten(0, 1)
    maps = builtin.similarity(rgb, "Red box")
    pred = torch.nn.functional.interpolate(maps[:, None], size=rgb.shape[1:3], mode="bilinear")[:, 0] > 0.5
    box = torch.as_tensor(env.layout.shape_index("box")).repeat_interleave(2)
    truth = frame.shape_index.flatten(0, 1) == box[:, None, None]
    iou = (pred & truth).flatten(1).sum(-1) / (pred | truth).flatten(1).sum(-1)
    assert iou.min() > 0.7, iou.tolist()


def test_similarity_contract_shape_and_range(builtin):
    rgb = torch.randint(0, 255, (3, 40, 70, 3), dtype=torch.uint8)
    maps = builtin.similarity(rgb, ["Red box", "chair", "tall blue box"])
    assert maps.shape == (3, MAP_SIZE, MAP_SIZE)
    assert maps.min() >= 0.0 and maps.max() <= 1.0
    multi = builtin.similarity_multi(rgb, [["Red box", "chair"]] * 3)
    assert multi.shape == (3, 2, MAP_SIZE, MAP_SIZE)
    assert torch.allclose(multi[:, 0], builtin.similarity(rgb, "Red box"))


def test_shipped_weights_are_small_and_record_their_heldout_iou():
    size_mb = BUILTIN_WEIGHTS.stat().st_size / 2**20
    assert size_mb < 20
    meta = BuiltinGrounder().metadata
    assert meta["heldout"]["positive_queries"] > 1000
    assert meta["heldout"]["iou_mean"] > 0.5


def test_missing_builtin_weights_say_how_to_rebuild_them(tmp_path):
    with pytest.raises(FileNotFoundError, match="train_builtin"):
        BuiltinGrounder(tmp_path / "absent.pt")


def test_clipseg_without_local_weights_says_how_to_provide_them(tmp_path):
    with pytest.raises((RuntimeError, FileNotFoundError), match="not available locally.*save_pretrained"):
        ClipSegGrounder(model_dir=tmp_path / "no_such_dir")


def test_clipseg_loads_from_local_files_only(monkeypatch):
    """With a transformers stand-in: the loader passes local_files_only=True and turns the cache
    miss (OSError) into the instructions."""
    calls = []

    class Missing:
        @classmethod
        def from_pretrained(cls, source, **kwargs):
            calls.append((source, kwargs))
            raise OSError("not in cache")

    fake = types.ModuleType("transformers")
    fake.CLIPSegProcessor = fake.CLIPSegForImageSegmentation = Missing
    monkeypatch.setitem(sys.modules, "transformers", fake)
    monkeypatch.delenv("COLF_MB_CLIPSEG_DIR", raising=False)
    with pytest.raises(FileNotFoundError, match="COLF_MB_CLIPSEG_DIR"):
        make_grounder("clipseg")
    assert calls == [("CIDAS/clipseg-rd64-refined", {"local_files_only": True})]


@pytest.mark.parametrize("text,match", [
    ("", "empty"), ("   ", "empty"), ("the", "no attribute word"),
    ("Red boxx", "unknown words.*knows: red, green"), ("red green box", "two colour words"),
])
def test_bad_instructions_give_clear_errors(builtin, text, match):
    with pytest.raises(ValueError, match=match):
        builtin.similarity(torch.zeros(1, 56, 96, 3, dtype=torch.uint8), text)


@pytest.mark.parametrize("shape,dtype", [((56, 96), torch.uint8), ((1, 56, 96, 4), torch.uint8), ((1, 4, 96, 3), torch.uint8),
                                         ((1, 56, 96, 3), torch.float32)])
def test_images_of_the_wrong_shape_or_type_give_clear_errors(builtin, shape, dtype):
    with pytest.raises(ValueError, match="images must"):
        builtin.similarity(torch.zeros(shape, dtype=dtype), "Red box")


def test_text_count_must_match_the_images(builtin):
    with pytest.raises(ValueError, match="2 texts for 3 images"):
        builtin.similarity(torch.zeros(3, 56, 96, 3, dtype=torch.uint8), ["Red box", "chair"])


def test_unknown_grounder_lists_the_choices():
    with pytest.raises(ValueError, match="valid choices: builtin, clipseg"):
        make_grounder("owlvit")


def test_ambiguous_text_with_both_cylinders_in_view(builtin):
    """Two green cylinders in view: the paper's centroid of all pixels lands between them; the
    largest component picks one of them, which the report pairs with the nearer cylinder."""
    env = make_scene("two_goal", seed=0)
    env.reset_to(torch.tensor([[-4.0, -2.5, 0.0]]), torch.tensor([[[-2.5, -0.5, 0.0], [-2.5, 0.5, 0.0]]]), env.goal_pos.clone())
    centroid = perceive_once(env, "Green cylinder", builtin)
    largest = perceive_once(env, "Green cylinder", builtin, cfg=LocalizeConfig(component="largest"))
    out = report(env, "Green cylinder", largest, largest["cameras"].looks)
    assert sorted(out["named_objects"]) == ["landmark0", "landmark1"]
    for r in out["robots"]:
        assert r["found"] and r["error_m"] < 0.15
    y = centroid["detection"].point[:, 1]
    assert (y.abs() < 1.0).all(), "the centroid of both cylinders' pixels lies between them (y = -1.5 and 1.5)"
