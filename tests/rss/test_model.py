"""The RSS model: paper 002 eq. (2), its gradients, and model files."""

import math

import numpy as np
import pytest

from optiloc.channel import lambertian_gain
from optiloc.errors import FileFormatError, InputError
from optiloc.rss import RssModel, load_model, rss_log_gradient, rss_prediction, save_model, tilted_normals

LEDS = np.array([[1.0, 1.0, 2.8], [3.0, 1.0, 2.8], [2.0, 3.0, 2.6]])


def test_prediction_is_the_lambertian_channel_times_the_gain():
    """With a detector of order 1 the model is paper 002's eq. (2) gain times G."""
    points = np.array([[2.2, 1.7, 0.9], [0.1, 3.9, 0.0]])
    normal = tilted_normals([0.2, -0.1])
    gains, orders = np.array([1.0, 2.0, 0.5]), np.array([1.0, 1.7, 0.6])
    for k, order in enumerate(orders):
        expected = gains[k] * lambertian_gain(LEDS[k], points, order=order, receiver_normals=normal)
        got = rss_prediction(LEDS, points, gains, orders, normals=normal)[:, k]
        np.testing.assert_allclose(got, expected, rtol=1e-13)


def test_light_from_behind_or_outside_the_field_of_view_reads_zero():
    above = rss_prediction(LEDS, [2.0, 2.0, 3.0], np.ones(3), np.ones(3))
    assert above.tolist() == [0.0, 0.0, 0.0]
    narrow = rss_prediction(LEDS, [1.0, 1.0, 0.0], np.ones(3), np.ones(3), half_fov_rad=math.radians(20.0))
    assert narrow[0] > 0.0 and narrow[1] == 0.0  # 35 deg off the receiver's axis


def test_log_gradient_matches_finite_differences():
    rng = np.random.default_rng(4)
    orders, detector = np.array([1.0, 2.5, 0.7]), 1.3
    for _ in range(5):
        position, tilt = rng.uniform([0, 0, 0], [4, 4, 1.5]), rng.normal(0.0, 0.2, 2)
        value, by_position, by_tilt = rss_log_gradient(LEDS, position, orders, detector, tilt)
        step = 1e-6
        for axis in range(3):
            shifted = position.copy()
            shifted[axis] += step
            numeric = (rss_log_gradient(LEDS, shifted, orders, detector, tilt)[0] - value) / step
            np.testing.assert_allclose(by_position[:, axis], numeric, rtol=1e-4, atol=1e-6)
        for axis in range(2):
            turned = tilt.copy()
            turned[axis] += step
            numeric = (rss_log_gradient(LEDS, position, orders, detector, turned)[0] - value) / step
            np.testing.assert_allclose(by_tilt[:, axis], numeric, rtol=1e-4, atol=1e-6)
        expected = np.log(rss_prediction(LEDS, position, np.ones(3), orders, detector_order=detector,
                                          normals=tilted_normals(tilt)))  # fmt: skip
        np.testing.assert_allclose(value, expected, rtol=1e-12)


def test_model_file_round_trip(tmp_path):
    model = RssModel(
        gains={"A": 1.5, "B": 0.7}, orders={"A": 1.2}, detector_order=1.1, relative_sigma=0.02,
        absolute_sigma=1e-4, saturation=9.0, gain_sigmas={"A": 0.01}, detector_order_sigma=0.003,
    )  # fmt: skip
    back = load_model(save_model(model, tmp_path / "model.yaml", ["B", "A"]))
    assert back == model
    assert load_model(save_model(model, tmp_path / "model.json")) == model
    gains, orders = back.parameters(["A", "B"])
    assert gains is not None and gains.tolist() == [1.5, 0.7] and orders.tolist() == [1.2, 1.0]
    with pytest.raises(InputError, match="no gain for LED 'C'"):
        back.parameters(["C"])


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ("leds: [{id: A, gain: 1.0}, {id: B}]", "leds[1].gain", "for every LED, or for none"),
        ("leds: [{id: A}, {id: A}]", "leds[1].id", "appears twice"),
        ("leds: [{id: A, gain: -1.0}]", "leds.0.gain", "greater than 0"),
        ("detector_order: fast", "detector_order", "valid number"),
        ("colour: red", "colour", "Extra inputs"),
        ("relative_sigma: 0.0", "", "cannot both be 0"),
        ("- 1", "", "expected a mapping"),
    ],
)
def test_model_file_errors_name_the_field(tmp_path, text, where, message):
    path = tmp_path / "model.yaml"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=message) as error:
        load_model(path)
    assert error.value.where.replace("[", ".").replace("]", "") == where.replace("[", ".").replace("]", "")
