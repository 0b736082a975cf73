import csv
from datetime import datetime

import cv2
import numpy as np
import pytest

from pixeldrive.data import Column, Dataset, import_folder, parse_mapping
from pixeldrive.envs.dataset import DatasetReplayEnv

STEER = [0, -16384, 32767, -32768, 8192, 0]
GAS = [0, 65535, 32768, 0, 65535, 13107]
BRAKE = [0, 0, 0, 65535, 0, 0]


def _images(folder, n=6, names=None):
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    images, names = [], names or [f"9d0c_2017_07_27_14_55_08_{10 * i + 16:02d}.png"
                                  for i in range(n)]
    for name in names:
        img = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
        cv2.imwrite(str(folder / name), img)
        images.append(img)
    return images, names


def _write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


@pytest.fixture
def europilot(tmp_path):
    images, names = _images(tmp_path / "img")
    rows = [[i, names[i], STEER[i], 0, BRAKE[i], GAS[i], i % 2] for i in range(6)]
    _write_csv(tmp_path / "drive.csv",
               ["id", "img", "wheel-axis", "clutch", "brake", "gas", "paddle-left"], rows)
    return tmp_path, images, names


def test_import_with_a_mapping_gives_frames_controls_and_timestamps(europilot):
    root, images, names = europilot
    s = import_folder(root / "img", root / "drive.csv",
                      "steer=wheel-axis:-32768:32767, accel=gas:0:65535,brake=brake:0:65535",
                      out=root / "ds", raw=True)
    assert s.steps == 5
    ds = Dataset(root / "ds")
    assert ds.source == "import" and ds.manifest["import"]["csv"] == "drive.csv"
    ep = ds.episode(0, raw=True)
    expected = [cv2.resize(cv2.cvtColor(im, cv2.COLOR_BGR2GRAY), (128, 128),
                           interpolation=cv2.INTER_AREA) for im in images]
    np.testing.assert_array_equal(ep.frames, np.stack(expected))
    np.testing.assert_array_equal(ep.raw, np.stack([im[:, :, ::-1] for im in images]))
    steer = -1 + 2 * (np.array(STEER[:5]) + 32768) / 65535
    np.testing.assert_allclose(ep.actions[:, 0], steer, atol=1e-6)
    np.testing.assert_allclose(ep.actions[:, 1], np.array(GAS[:5]) / 65535, atol=1e-6)
    np.testing.assert_allclose(ep.actions[:, 2], np.array(BRAKE[:5]) / 65535, atol=1e-6)
    assert np.isnan(ep.rewards).all()
    assert ep.truncations.tolist() == [False] * 4 + [True] and not ep.terminations.any()
    t0 = datetime(2017, 7, 27, 14, 55, 8).timestamp()
    np.testing.assert_allclose(ep.timestamps, [t0 + (10 * i + 16) / 100 for i in range(6)])
    info = ep.info(3)
    assert info["image"] == names[3] and info["paddle-left"] == 1.0 and info["id"] == 3.0
    assert ds.verify().ok


def test_preset_matches_the_explicit_mapping_and_imports_append(europilot):
    root, _, _ = europilot
    import_folder(root / "img", root / "drive.csv", out=root / "ds", preset="europilot")
    import_folder(root / "img", root / "drive.csv", out=root / "ds", preset="europilot")
    ds = Dataset(root / "ds")
    assert len(ds) == 2
    np.testing.assert_array_equal(ds.episode(0).actions, ds.episode(1).actions)
    assert ds.episode(0).actions[2, 0] == pytest.approx(1.0)
    env = DatasetReplayEnv(ds)
    obs, _ = env.reset()
    assert obs.shape == (4, 128, 128)


def test_columns_are_found_by_name_and_frames_by_sorted_file_name(tmp_path):
    images, names = _images(tmp_path / "frames", names=[f"f{i:03d}.png" for i in range(4)])
    _write_csv(tmp_path / "log.csv", ["Timestamp", "Steering", "Throttle", "Brake"],
               [[0.5 * i, -0.5 + 0.25 * i, 1, 0] for i in range(4)])
    s = import_folder(tmp_path / "frames", tmp_path / "log.csv", out=tmp_path / "ds")
    ep = Dataset(tmp_path / "ds").episode(s.index)
    np.testing.assert_allclose(ep.actions[:, 0], [-0.5, -0.25, 0.0])
    np.testing.assert_allclose(ep.timestamps, [0, 0.5, 1.0, 1.5])
    assert [ep.info(k)["image"] for k in range(4)] == names


def test_raw_values_outside_the_control_range_need_a_range(europilot):
    root, _, _ = europilot
    with pytest.raises(ValueError, match=r"wheel-axis.*--map steer=wheel-axis:LO:HI"):
        import_folder(root / "img", root / "drive.csv", out=root / "ds")
    with pytest.raises(ValueError, match="no column 'wheel'"):
        import_folder(root / "img", root / "drive.csv", "steer=wheel", out=root / "ds")
    assert not (root / "ds" / "episodes").exists() or not list((root / "ds").rglob("*.h5"))


def test_a_missing_image_is_named_with_its_row(europilot):
    root, _, names = europilot
    (root / "img" / names[4]).unlink()
    with pytest.raises(FileNotFoundError, match=f"CSV row 6: image .*{names[4]}"):
        import_folder(root / "img", root / "drive.csv", out=root / "ds", preset="europilot")
    assert len(Dataset(root / "ds")) == 0  # nothing half-imported


def test_parse_mapping():
    m = parse_mapping("steer=wheel:-100:100,brake=pedal:255:0", preset=None)
    assert m == {"steer": Column("wheel", -100.0, 100.0), "brake": Column("pedal", 255.0, 0.0)}
    assert parse_mapping("image=a:b:c")["image"] == Column("a:b:c")
    assert parse_mapping({"accel": "gas"}, preset="europilot")["accel"] == Column("gas")
    with pytest.raises(ValueError, match="fields are"):
        parse_mapping("speed=x")
    with pytest.raises(ValueError, match="FIELD=COLUMN"):
        parse_mapping("steer")
    with pytest.raises(ValueError, match="unknown preset"):
        parse_mapping(None, preset="nope")
