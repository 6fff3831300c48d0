"""Continuous shape distributions: affine shape space, matching errors and a PCA shape model.

All three implement the `planargrasp.shapes.ShapeDistribution` protocol with ``is_finite``
False: ``sample(n, rng=...)`` draws ``n`` counter-clockwise `ClosedBSpline` shapes and
``enumerate()`` raises `TypeError`. Each lives in its own module; this one gathers them.

* `AffineShapeSpace` (`planargrasp.affine_space`, paper Eqs. 4-5): control points ``a = W q``
  of a base curve seen through a random affine camera, ``q`` Gaussian or from a user sampler.
* `MatchingErrorModel` (`planargrasp.matching`, paper Figs. 1-2): keypoint matching noise
  propagated through the least-squares affine fit from a template to a scene, inverted onto the
  scene outline.
* `PCAShapeModel` (`planargrasp.pca`): a point-distribution model of a class of aligned shapes,
  Gaussian in the weights of its principal modes.

Orientation: a sample whose signed area is not positive (a mirror image, e.g. an affine map with
negative determinant) is not a view of the object; all three models reject such draws and draw
again (so the distributions are the given ones conditioned on a positive area). A model that
keeps producing them raises `InputError` instead of looping forever.
"""

from __future__ import annotations

from planargrasp.affine_space import IDENTITY_Q, AffineShapeSpace
from planargrasp.matching import MatchingErrorModel
from planargrasp.pca import PCAShapeModel

__all__ = ["IDENTITY_Q", "AffineShapeSpace", "MatchingErrorModel", "PCAShapeModel"]
