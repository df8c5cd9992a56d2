"""`BodyModels`, what an adapter is given: it pickles as its root, and its hand PCA and
rest pelvis are the body package's (the rest pelvis follows ``v_template``)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import torch

from pipeline.body.forward import rest_pelvis
from pipeline.body.models import body_layer, hand_pca
from pipeline.sources.base import BodyModels


def test_body_models_pickle_as_their_root(body_models):
    again = pickle.loads(pickle.dumps(body_models))
    assert again == body_models and again.root == body_models.root


@pytest.mark.parametrize("family, gender", [("smplx", "male"), ("smplh", "neutral")])
def test_hand_pca_is_the_models(body_models, family, gender):
    for got, expected in zip(body_models.hand_pca(family, gender), hand_pca(body_models.root, family, gender),
                             strict=True):
        np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("family, gender, num_betas", [("smplx", "male", 10), ("smplh", "neutral", 16)])
def test_rest_pelvis_is_the_layers(body_models, family, gender, num_betas):
    betas = np.random.default_rng(0).normal(size=num_betas)
    layer = body_layer(body_models.root, family, gender, num_betas=num_betas, dtype=torch.float64)
    expected = rest_pelvis(layer, betas)
    np.testing.assert_allclose(body_models.rest_pelvis(family, gender, betas), expected, atol=1e-12)
    # the pelvis is a weighted mean of template vertices: a shifted template shifts it alike
    shift = np.array([0.1, -0.2, 0.3])
    template = layer.v_template.numpy() + shift
    moved = body_models.rest_pelvis(family, gender, betas, v_template=template)
    np.testing.assert_allclose(moved, expected + shift, atol=1e-9)
    assert BodyModels(body_models.root).rest_pelvis(family, gender, betas).shape == (3,)
