"""The virtual speaker's lower face: articulatory parameters -> 34 landmarks -> a grayscale image.

Landmarks (pixels, x right, y down, in a ``WIDTH x HEIGHT`` image), in the order of :data:`GROUPS`:
12 outer-lip points (left corner, five along the upper lip, right corner, five back along the lower lip),
8 inner-lip points (left corner, three upper, right corner, three lower) and 14 jaw points from the left
jaw angle round the chin to the right one, 34 in all as in the paper.

Images: skin with soft shading, the neck below the jaw line, lips darker than skin, the mouth cavity dark,
upper teeth visible as the lips part and the upper lip rises, lower teeth as the jaw drops, the tongue
between them for /th dh l/ and open vowels. Drawn with Pillow at twice the size and downsampled, for
anti-aliased edges.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

WIDTH, HEIGHT = 128, 112
GROUPS = {"outer_lip": [0, 12], "inner_lip": [12, 20], "jaw": [20, 34]}
N_POINTS = 34
_CX, _CY = 64.0, 50.0
_SKIN, _NECK, _LIP, _CAVITY, _TEETH, _TONGUE = 168, 118, 112, 28, 222, 84


def landmarks(params: np.ndarray) -> np.ndarray:
    """Landmarks ``(n_frames, 34, 2)`` from parameter tracks ``(n_frames, 8)`` (face-centred, no head pose).

    Parameters
    ----------
    params : array ``(n_frames, 8)``
        The articulatory parameters of :data:`common.corpus.articulation.PARAMS`, each in [0, 1]; the last
        two (teeth, tongue) do not move points.

    Returns
    -------
    float32 array ``(n_frames, 34, 2)``
        Pixels, in the order of :data:`GROUPS` (see the module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> rest, open_jaw = np.full((1, 8), 0.3), np.full((1, 8), 0.3)
    >>> open_jaw[0, 0] = 1.0
    >>> lm = landmarks(rest)
    >>> lm.shape, lm.dtype.name, round(float(lm[0, 0, 0]), 1), round(float(lm[0, 6, 0]), 1)    # the lip corners
    ((1, 34, 2), 'float32', 45.2, 82.8)
    >>> bool(landmarks(open_jaw)[0, 27, 1] > lm[0, 27, 1] + 10)                   # the chin drops
    True
    """
    jaw, ap, rnd, spr, rai, lab = (params[:, k] for k in range(6))
    n = len(params)
    half_w = 21.0 * (1 + 0.28 * (spr - 0.35) - 0.30 * rnd)           # mouth half-width
    raise_px = 2.5 * rai + 1.5 * lab
    jaw_px = 20.0 * jaw
    gap = np.maximum(ap, 0) * (2.0 + 0.6 * jaw_px) * (1 - 0.9 * lab)   # inner-lip gap at the centre
    up_in = _CY - 1.0 - raise_px                                      # upper inner lip, centre
    lo_in = up_in + gap
    up_th = 6.5 + 1.5 * rnd                                           # lip thicknesses
    lo_th = 8.0 + 2.0 * rnd - 3.5 * lab
    corner_y = _CY + 0.5 + 0.25 * gap - 1.5 * (spr - 0.35)
    inner_w = half_w * (0.82 - 0.25 * rnd)

    pts = np.zeros((n, N_POINTS, 2))
    # outer lip: corners and five points along each lip (x fractions of the half-width)
    xs = np.array([-0.62, -0.25, 0.0, 0.25, 0.62])
    pts[:, 0] = np.stack([_CX - half_w, corner_y], 1)
    pts[:, 6] = np.stack([_CX + half_w, corner_y], 1)
    bow = np.array([0.8, 1.0, 0.82, 1.0, 0.8])  # Cupid's bow: the centre dips
    for k, (x, b) in enumerate(zip(xs, bow)):
        shape = (1 - x * x) ** 0.6
        pts[:, 1 + k, 0] = _CX + x * half_w
        pts[:, 1 + k, 1] = corner_y + (up_in - corner_y) * shape - up_th * b * shape
    for k, x in enumerate(xs[::-1]):
        shape = (1 - x * x) ** 0.7
        pts[:, 7 + k, 0] = _CX + x * half_w
        pts[:, 7 + k, 1] = corner_y + (lo_in - corner_y) * shape + lo_th * shape
    # inner lip: corners, three upper, three lower
    ixs = np.array([-0.5, 0.0, 0.5])
    pts[:, 12] = np.stack([_CX - inner_w, corner_y], 1)
    pts[:, 16] = np.stack([_CX + inner_w, corner_y], 1)
    for k, x in enumerate(ixs):
        shape = (1 - x * x) ** 0.5
        pts[:, 13 + k] = np.stack([_CX + x * inner_w, corner_y + (up_in - corner_y) * shape], 1)
    for k, x in enumerate(ixs[::-1]):
        shape = (1 - x * x) ** 0.5
        pts[:, 17 + k] = np.stack([_CX + x * inner_w, corner_y + (lo_in - corner_y) * shape], 1)
    # jaw: an arc from ear to ear whose lower part drops with the jaw
    ang = np.linspace(np.pi * 0.08, np.pi * 0.92, 14)
    ax, ay = 56.0, 36.0
    for k, a in enumerate(ang):
        drop = np.sin(a) ** 2
        pts[:, 20 + k, 0] = _CX - ax * np.cos(a) * (1 + 0.02 * jaw)
        pts[:, 20 + k, 1] = _CY + 6 + (ay + jaw_px * 1.1) * np.sin(a) * (0.6 + 0.4 * drop)
    return pts.astype(np.float32)


def head_motion(n_frames: int, fps: float, rng: np.random.Generator, amount: float = 1.0):
    """Small smooth head motion: per frame rotation (rad), scale and translation (px), as sums of slow
    sinusoids with random phases.

    Parameters
    ----------
    n_frames : int
    fps : float
    rng : numpy.random.Generator
        Draws the sinusoids' frequencies (0.15-0.8 Hz), phases and weights.
    amount : float
        Scales every component's deviation (0: no motion).

    Returns
    -------
    rot, scale, dx, dy : float arrays ``(n_frames,)``
        As :func:`apply_pose` takes them; ``scale`` about 1, the others about 0.

    Examples
    --------
    >>> import numpy as np
    >>> rot, scale, dx, dy = head_motion(5, 25.0, np.random.default_rng(0))
    >>> rot.shape, round(float(scale[0]), 3), round(float(dx[0]), 2)
    ((5,), 1.007, 0.81)
    >>> [float(np.abs(x).max()) for x in head_motion(5, 25.0, np.random.default_rng(0), amount=0)[::2]]
    [0.0, 0.0]
    """
    t = np.arange(n_frames) / fps

    def slow(scale):
        f = rng.uniform(0.15, 0.8, 3)
        ph = rng.uniform(0, 2 * np.pi, 3)
        w = rng.normal(0, 1, 3)
        return scale * amount * (w[:, None] * np.sin(2 * np.pi * f[:, None] * t[None] + ph[:, None])).sum(0) / 1.7

    return slow(0.025), 1 + slow(0.015), slow(1.2), slow(1.0)


def apply_pose(points: np.ndarray, rot, scale, dx, dy) -> np.ndarray:
    """Rotate and scale ``(n_frames, P, 2)`` points about the image centre, then translate.

    Parameters
    ----------
    points : array ``(n_frames, P, 2)``
        Pixels, x right and y down.
    rot, scale, dx, dy : float arrays ``(n_frames,)``
        Rotation (rad), scale, and translation (px) per frame, e.g. from :func:`head_motion`.

    Returns
    -------
    float32 array ``(n_frames, P, 2)``

    Examples
    --------
    >>> import numpy as np
    >>> top = np.array([[[64.0, 0.0]]])                       # 56 px above the centre (64, 56)
    >>> apply_pose(top, np.array([np.pi / 2]), np.array([1.0]), np.array([2.0]), np.array([0.0])).tolist()
    [[[122.0, 56.0]]]
    """
    c = np.array([WIDTH / 2, HEIGHT / 2])
    p = points - c
    cos, sin = np.cos(rot)[:, None], np.sin(rot)[:, None]
    x = scale[:, None] * (cos * p[..., 0] - sin * p[..., 1]) + c[0] + dx[:, None]
    y = scale[:, None] * (sin * p[..., 0] + cos * p[..., 1]) + c[1] + dy[:, None]
    return np.stack([x, y], -1).astype(np.float32)


@lru_cache(maxsize=4)
def _background(supersample: int) -> np.ndarray:
    h, w = HEIGHT * supersample, WIDTH * supersample
    yy, xx = np.mgrid[0:h, 0:w] / supersample
    shade = _SKIN - 14 * ((xx - _CX) / 64) ** 2 - 10 * (yy / HEIGHT)
    shade -= 12 * np.exp(-(((xx - _CX) / 12) ** 2 + ((yy - 18) / 6) ** 2))  # shadow under the nose
    return np.clip(shade, 0, 255).astype(np.uint8)




def render(points: np.ndarray, params: np.ndarray, supersample: int = 2) -> np.ndarray:
    """One grayscale frame ``(HEIGHT, WIDTH)`` uint8 from posed landmarks ``(34, 2)`` and parameters ``(8,)``.

    Parameters
    ----------
    points : array ``(34, 2)``
        Landmarks in pixels (as :func:`landmarks`, possibly posed by :func:`apply_pose`).
    params : array ``(8,)``
        The frame's articulatory parameters: ``params[6]`` (teeth), ``params[7]`` (tongue) and ``params[0]``
        (jaw, for the lower teeth) shade the mouth.
    supersample : int
        Drawn at this many times the size, then blurred and downsampled.

    Returns
    -------
    uint8 array ``(HEIGHT, WIDTH)``

    Examples
    --------
    >>> import numpy as np
    >>> params = np.full(8, 0.3)
    >>> img = render(landmarks(params[None])[0], params)
    >>> img.shape, img.dtype.name, bool(img[56, 64] < img[10, 64])          # the lower lip darker than skin
    ((112, 128), 'uint8', True)
    """
    from PIL import Image, ImageDraw, ImageFilter

    s = supersample
    img = Image.fromarray(_background(s).copy())
    draw = ImageDraw.Draw(img)
    P = [(float(x) * s, float(y) * s) for x, y in points]
    jaw = P[20:34]
    # neck: everything below the jaw line
    draw.polygon(jaw + [(WIDTH * s, HEIGHT * s), (0, HEIGHT * s)], fill=_NECK)
    draw.polygon(jaw[::-1] + [(jaw[0][0], jaw[0][1] - 2 * s)], fill=_SKIN - 8)
    draw.polygon(P[0:12], fill=_LIP)
    inner = P[12:20]
    cavity = Image.new("L", img.size, 0)
    ImageDraw.Draw(cavity).polygon(inner, fill=255)
    mouth = Image.new("L", img.size, _CAVITY)
    md = ImageDraw.Draw(mouth)
    teeth, tongue = float(params[6]), float(params[7])
    up_y = min(p[1] for p in P[13:16])
    lo_y = max(p[1] for p in P[17:20])
    left, right = inner[0][0], inner[4][0]
    tooth_h = (2.0 + 3.0 * teeth) * s
    if teeth > 0.05:
        md.rectangle([left, up_y - s, right, up_y + tooth_h],
                     fill=int(_CAVITY + (_TEETH - _CAVITY) * min(1, teeth * 1.3)))
        lower_vis = teeth * float(params[0])
        if lower_vis > 0.05:
            md.rectangle([left, lo_y - (1.5 + 2.5 * lower_vis) * s, right, lo_y + s],
                         fill=int(_CAVITY + (_TEETH - 20 - _CAVITY) * min(1, lower_vis * 1.5)))
    if tongue > 0.05:
        cx = (left + right) / 2
        tw = (right - left) * 0.32
        top = lo_y - (lo_y - up_y) * (0.25 + 0.55 * tongue)
        md.ellipse([cx - tw, top, cx + tw, lo_y + 3 * s], fill=_TONGUE)
    img.paste(mouth, (0, 0), cavity)
    img = img.filter(ImageFilter.GaussianBlur(radius=0.6 * s))
    img = img.resize((WIDTH, HEIGHT), Image.BILINEAR)
    return np.asarray(img, dtype=np.uint8)
