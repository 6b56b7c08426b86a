"""Distance NMS (== sequential greedy reference) and DROW's voting grid."""
import numpy as np
import torch

from lidar3d.models.lidar2d.postprocess import distance_nms, postprocess, vote_grid


def greedy_reference(centers, scores, radius, thresh):
    order = [i for i in np.argsort(-scores, kind="stable") if scores[i] > thresh]
    kept = []
    for i in order:
        if all(np.linalg.norm(centers[i] - centers[j]) >= radius for j in kept):
            kept.append(i)
    return kept


def test_nms_equals_greedy_reference():
    rng = np.random.default_rng(0)
    for trial in range(5):
        c = rng.uniform(-3, 3, (300, 2)).astype(np.float32)
        s = rng.random(300).astype(np.float32)
        kc, ks, assign = distance_nms(torch.from_numpy(c), torch.from_numpy(s), radius=0.5, score_thresh=0.2)
        ref = greedy_reference(c, s, 0.5, 0.2)
        np.testing.assert_allclose(kc.numpy(), c[ref])
        np.testing.assert_allclose(ks.numpy(), s[ref])
        a = assign.numpy()
        assert (a[s <= 0.2] == -1).all() and (a[s > 0.2] >= 0).all()
        kept_rank = {int(i): r for r, i in enumerate(ref)}
        for i, r in kept_rank.items():
            assert a[i] == r                    # a kept vote supports itself
        d = np.linalg.norm(c[:, None] - kc.numpy()[None], axis=-1)
        assert (d[np.arange(300)[a >= 0], a[a >= 0]] < 0.5).all()


def test_nms_empty_and_dispatch():
    c, s, a = distance_nms(torch.zeros(5, 2), torch.zeros(5), score_thresh=0.1)
    assert c.shape == (0, 2) and (a == -1).all()
    try:
        postprocess(torch.zeros(1, 2), torch.ones(1), dict(type="mean-shift"))
    except KeyError as err:
        assert "mean-shift" in str(err)
    else:
        raise AssertionError("unknown post-processing type must raise")


def test_vote_grid_finds_two_people():
    rng = np.random.default_rng(1)
    a = rng.normal([2.0, 1.0], 0.03, (20, 2))
    b = rng.normal([-1.0, 3.0], 0.03, (12, 2))
    noise = rng.uniform(-5, 5, (10, 2))
    votes = torch.tensor(np.concatenate([a, b, noise]), dtype=torch.float32)
    scores = torch.tensor([0.9] * 20 + [0.8] * 12 + [0.1] * 10)
    c, s, assign = vote_grid(votes, scores, peak_thresh=1.0)
    assert c.shape == (2, 2)
    np.testing.assert_allclose(c[0].numpy(), [2.0, 1.0], atol=0.05)
    np.testing.assert_allclose(c[1].numpy(), [-1.0, 3.0], atol=0.05)
    assert s[0] > s[1] > 0.5
    assert (assign[:20] == 0).all() and (assign[20:32] == 1).all()
    c2, s2, _ = postprocess(votes, scores, dict(type="vote", peak_thresh=1.0))
    assert torch.equal(c, c2)
