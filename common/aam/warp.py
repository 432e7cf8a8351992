"""Piecewise-affine warps between a template shape and frames, over a Delaunay triangulation.

The template is the mean shape in template pixel coordinates. Each template pixel inside the triangulated
region has a triangle and barycentric coordinates, computed once; warping a frame to the template is then one
matrix product (the pixel's source position is the barycentric mix of the frame's landmarks) and a bilinear
lookup, vectorised over pixels.
"""

from __future__ import annotations

import numpy as np


def _barycentric(tri_pts: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Barycentric coordinates ``(n, 3)`` of points ``(n, 2)`` in triangles ``(n, 3, 2)``."""
    a, b, c = tri_pts[:, 0], tri_pts[:, 1], tri_pts[:, 2]
    v0, v1, v2 = b - a, c - a, xy - a
    d00 = (v0 * v0).sum(1)
    d01 = (v0 * v1).sum(1)
    d11 = (v1 * v1).sum(1)
    d20 = (v2 * v0).sum(1)
    d21 = (v2 * v1).sum(1)
    den = d00 * d11 - d01 * d01
    den = np.where(np.abs(den) < 1e-12, 1e-12, den)
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    return np.stack([1 - v - w, v, w], 1)


def point_in_polygon(poly: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Even-odd rule for points ``(n, 2)`` against a polygon ``(m, 2)``.

    Parameters
    ----------
    poly : array ``(m, 2)``
        The polygon's vertices in order.
    xy : array ``(n, 2)``

    Returns
    -------
    bool array ``(n,)``

    Examples
    --------
    >>> import numpy as np
    >>> square = np.array([[0., 0.], [2., 0.], [2., 2.], [0., 2.]])
    >>> point_in_polygon(square, np.array([[1., 1.], [3., 1.]])).tolist()
    [True, False]
    """
    x, y = xy[:, 0], xy[:, 1]
    inside = np.zeros(len(xy), dtype=bool)
    m = len(poly)
    for i in range(m):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % m]
        cross = ((y1 > y) != (y2 > y)) & (x < (x2 - x1) * (y - y1) / ((y2 - y1) + 1e-12) + x1)
        inside ^= cross
    return inside


class Template:
    """The template frame: mean shape, triangles, pixel grid and the two appearance regions.

    Parameters
    ----------
    mean_shape : (P, 2)
        In template pixel coordinates.
    size : (width, height)
        Template image size.
    inner_lip : list of int
        Indices of the inner-lip contour (in order) within the modelled points; triangles whose centroid
        lies inside it form the inner-mouth region, the others the jaw-and-lips region.
    top : float
        Template pixels above this row are left out of the face region (the nose, for real faces).

    Attributes
    ----------
    mean_shape : float array ``(n_points, 2)``
    size : tuple ``(width, height)``
    top : float
    triangles : int32 array ``(n_triangles, 3)``
        The Delaunay triangulation of the mean shape.
    pixels : array ``(n_pix, 2)``
        The face region's template pixels (x, y): inside a triangle and not above ``top``.
    pixel_index : tuple of arrays ``(n_pix,)``
        Their rows and columns in the template image.
    pixel_triangle : int32 array ``(n_pix,)``
        The triangle of each pixel.
    bary : array ``(n_pix, 3)``
        Each pixel's barycentric coordinates in its triangle.
    triangle_is_mouth : bool array ``(n_triangles,)``
    mouth : bool array ``(n_pix,)``
        The inner-mouth region.
    n_pixels : int
        ``n_pix``.

    Examples
    --------
    >>> import numpy as np
    >>> mean = np.array([[2., 2.], [17., 2.], [17., 17.], [2., 17.], [9.5, 9.5]])
    >>> T = Template(mean, (20, 20), inner_lip=[])
    >>> T.n_pixels, T.triangles.shape, int(T.mouth.sum()), bool(np.allclose(T.source_positions(mean), T.pixels))
    (256, (4, 3), 0, True)
    >>> ramp = np.tile(np.arange(20, dtype=np.float32), (20, 1))      # each pixel's value is its x
    >>> v = T.sample(ramp, mean)
    >>> v.shape, v.dtype, bool(np.allclose(v, T.pixels[:, 0]))
    ((256,), dtype('float32'), True)
    >>> T.to_image(v, fill=-1).shape, float(T.to_image(v, fill=-1)[0, 0]), T.nearest_pixel().shape
    ((20, 20), -1.0, (20, 20))
    >>> bool(np.allclose(T.smooth(np.ones(T.n_pixels), 2.0), 1))      # the edge keeps its level
    True
    """

    def __init__(self, mean_shape: np.ndarray, size: tuple[int, int], inner_lip: list[int], top: float = 0.0,
                 saved: dict | None = None):
        self.mean_shape = np.asarray(mean_shape, dtype=np.float64)
        self.size = (int(size[0]), int(size[1]))
        self.top = float(top)
        w, h = self.size
        yy, xx = np.mgrid[0:h, 0:w]
        grid = np.stack([xx.ravel(), yy.ravel()], 1).astype(np.float64)
        if saved is None:
            from scipy.spatial import Delaunay  # here: a saved template (saved=) is drawn without SciPy's

            delaunay = Delaunay(self.mean_shape)
            self.triangles = delaunay.simplices.astype(np.int32)
            simplex = delaunay.find_simplex(grid)
        else:
            self.triangles = np.asarray(saved["triangles"], dtype=np.int32)
            simplex = np.asarray(saved["simplex"], dtype=np.int64)
            self._nearest = np.asarray(saved["nearest"], dtype=np.int64)
            if simplex.shape != (h * w,) or self._nearest.shape != (h, w):
                raise ValueError(f"a saved template of {w}x{h} pixels holds a grid of {simplex.shape} and "
                                 f"{self._nearest.shape}")
        self._simplex = simplex
        keep = (simplex >= 0) & (grid[:, 1] >= self.top)
        self.pixels = grid[keep]                                     # (n_pix, 2) x, y
        self.pixel_index = (yy.ravel()[keep], xx.ravel()[keep])      # rows, cols into the template image
        self.pixel_triangle = simplex[keep].astype(np.int32)
        tri_pts = self.mean_shape[self.triangles[self.pixel_triangle]]
        self.bary = _barycentric(tri_pts, self.pixels)               # (n_pix, 3)
        centroids = self.mean_shape[self.triangles].mean(1)
        inner = point_in_polygon(self.mean_shape[inner_lip], centroids) if inner_lip else np.zeros(len(centroids), bool)
        self.triangle_is_mouth = inner
        self.mouth = inner[self.pixel_triangle]                      # (n_pix,) bool

    def saved(self) -> dict:
        """What rebuilds this template without the triangulation (``Template(..., saved=...)``): the triangles,
        each pixel's triangle (-1 outside) and :meth:`nearest_pixel`."""
        return {"triangles": self.triangles, "simplex": self._simplex.astype(np.int32),
                "nearest": self.nearest_pixel().astype(np.int32)}

    @property
    def n_pixels(self) -> int:
        """The number of template pixels in the face region."""
        return len(self.pixels)

    def source_positions(self, shape: np.ndarray) -> np.ndarray:
        """Where each template pixel comes from in a frame whose landmarks are ``shape`` ``(P, 2)``.

        Parameters
        ----------
        shape : array ``(n_points, 2)``

        Returns
        -------
        array ``(n_pix, 2)``
            Source positions (x, y) in the frame.
        """
        tri = self.triangles[self.pixel_triangle]                    # (n_pix, 3)
        return np.einsum("nk,nkd->nd", self.bary, shape[tri])

    def sample(self, image: np.ndarray, shape: np.ndarray) -> np.ndarray:
        """Warp ``image`` (h, w) or (h, w, c) with landmarks ``shape`` to the template: ``(n_pix,)`` or
        ``(n_pix, c)`` float32.

        Parameters
        ----------
        image : array ``(h, w)`` or ``(h, w, c)``
        shape : array ``(n_points, 2)``
            The image's landmarks.

        Returns
        -------
        float32 array ``(n_pix,)`` or ``(n_pix, c)``
        """
        return bilinear(image, self.source_positions(shape))

    def nearest_pixel(self) -> np.ndarray:
        """``(h, w)`` index into the region's pixels of the nearest region pixel, for every template pixel.

        Computed on first use and kept.

        Returns
        -------
        int64 array ``(h, w)``
        """
        if getattr(self, "_nearest", None) is None:
            from scipy.ndimage import distance_transform_edt

            w, h = self.size
            index = np.full((h, w), -1, dtype=np.int64)
            index[self.pixel_index] = np.arange(self.n_pixels)
            _, (rr, cc) = distance_transform_edt(index < 0, return_indices=True)
            self._nearest = index[rr, cc]
        return self._nearest

    def smooth(self, values: np.ndarray, sigma: float) -> np.ndarray:
        """Gaussian smoothing (``sigma`` template pixels) of pixel values ``(n_pix,)`` or ``(n, n_pix)`` within the
        face region (normalised, so the region's edge keeps its level).

        Parameters
        ----------
        values : array ``(n_pix,)`` or ``(n, n_pix)``
        sigma : float
            In template pixels; ``sigma <= 0`` returns ``values`` unchanged.

        Returns
        -------
        array, the shape of ``values`` (float32 when smoothed)
        """
        from scipy.ndimage import gaussian_filter

        if sigma <= 0:
            return values
        v = np.atleast_2d(values)
        w, h = self.size
        imgs = np.zeros((len(v), h, w), dtype=np.float32)
        imgs[:, self.pixel_index[0], self.pixel_index[1]] = v
        weight = np.zeros((h, w), dtype=np.float32)
        weight[self.pixel_index] = 1.0
        num = gaussian_filter(imgs, (0, sigma, sigma), mode="constant")
        den = np.maximum(gaussian_filter(weight, sigma, mode="constant"), 1e-6)
        out = (num / den)[:, self.pixel_index[0], self.pixel_index[1]]
        return out if np.ndim(values) == 2 else out[0]

    def to_image(self, values: np.ndarray, fill: float = 0.0) -> np.ndarray:
        """Template pixel values ``(n_pix,)`` as a template image ``(h, w)``.

        Parameters
        ----------
        values : array ``(n_pix,)``
        fill : float
            Level of the pixels outside the face region.

        Returns
        -------
        float32 array ``(h, w)``
        """
        w, h = self.size
        img = np.full((h, w), fill, dtype=np.float32)
        img[self.pixel_index] = values
        return img


def bilinear(image: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Bilinear lookup of ``image`` (h, w) or (h, w, c) at points ``(n, 2)`` (x, y), clamped at the border:
    ``(n,)`` or ``(n, c)`` float32.

    Parameters
    ----------
    image : array ``(h, w)`` or ``(h, w, c)``
    xy : array ``(n, 2)``
        Positions (x, y); clamped to ``[0, w - 1.001]`` and ``[0, h - 1.001]``.

    Returns
    -------
    float32 array ``(n,)`` or ``(n, c)``

    Examples
    --------
    >>> import numpy as np
    >>> ramp = np.tile(np.arange(20, dtype=np.float32), (20, 1))
    >>> [round(float(v), 3) for v in bilinear(ramp, np.array([[3.5, 0.0], [100.0, 0.0]]))]
    [3.5, 18.999]
    """
    h, w = image.shape[:2]
    x = np.clip(xy[:, 0], 0, w - 1.001)
    y = np.clip(xy[:, 1], 0, h - 1.001)
    x0 = x.astype(np.int64)
    y0 = y.astype(np.int64)
    fx, fy = x - x0, y - y0
    if image.ndim == 3:
        fx, fy = fx[:, None], fy[:, None]
    img = image.astype(np.float32, copy=False)
    top = img[y0, x0] * (1 - fx) + img[y0, x0 + 1] * fx
    bot = img[y0 + 1, x0] * (1 - fx) + img[y0 + 1, x0 + 1] * fx
    return (top * (1 - fy) + bot * fy).astype(np.float32)


def warp_to_image(template: Template, values: np.ndarray, shape: np.ndarray, size: tuple[int, int],
                  background: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Render template pixel values ``(n_pix,)`` or ``(n_pix, c)`` onto an image of ``size`` (w, h) whose
    landmarks are ``shape`` (the inverse warp: each output pixel inside a triangle of ``shape`` takes the
    template value at the same barycentric position of the mean shape's triangle).

    ``background`` is the level of the pixels the face does not cover; outside its region the template holds
    the nearest region pixel's value, which bilinear lookups at the face's edge mix in, so the edge keeps
    its colour.

    Parameters
    ----------
    template : Template
    values : array ``(n_pix,)`` or ``(n_pix, c)``
    shape : array ``(n_points, 2)``
        The landmarks in the output image.
    size : tuple ``(width, height)``
    background : float

    Returns
    -------
    image : float32 array ``(h, w)`` or ``(h, w, c)``
    covered : bool array ``(h, w)``
        The pixels the face covers.

    Examples
    --------
    >>> import numpy as np
    >>> mean = np.array([[2., 2.], [17., 2.], [17., 17.], [2., 17.], [9.5, 9.5]])
    >>> T = Template(mean, (20, 20), inner_lip=[])
    >>> out, covered = warp_to_image(T, T.pixels[:, 0], mean + 10, (40, 40))     # moved 10 px right and down
    >>> out.shape, int(covered.sum()), float(out[15, 17]), float(out[0, 0])
    ((40, 40), 256, 7.0, 0.0)
    """
    w, h = size
    values = np.asarray(values, dtype=np.float32)
    chans = values.shape[1:]
    out = np.full((h, w) + chans, background, dtype=np.float32)
    covered = np.zeros((h, w), dtype=bool)
    timg = values[template.nearest_pixel()].astype(np.float32)
    shape = np.asarray(shape, dtype=np.float64)
    srcs, rs, cs = [], [], []
    for tri in template.triangles:
        pts = shape[tri]
        x0, y0 = np.floor(pts.min(0)).astype(int)
        x1, y1 = np.ceil(pts.max(0)).astype(int)
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w - 1), min(y1, h - 1)
        if x1 < x0 or y1 < y0:
            continue
        # barycentric coordinates of the box's pixels from the triangle's inverse affine map
        (ax, ay), (bx, by), (cx, cy) = pts
        e1x, e1y, e2x, e2y = bx - ax, by - ay, cx - ax, cy - ay
        det = e1x * e2y - e2x * e1y
        if abs(det) < 1e-12:
            det = 1e-12
        dx = np.arange(x0, x1 + 1, dtype=np.float64) - ax
        dy = np.arange(y0, y1 + 1, dtype=np.float64)[:, None] - ay
        v = (e2y * dx - e2x * dy) / det
        u = (e1x * dy - e1y * dx) / det
        inside = (v >= -1e-6) & (u >= -1e-6) & (v + u <= 1 + 1e-6)
        rr, cc = np.nonzero(inside)
        if not len(rr):
            continue
        v, u = v[rr, cc], u[rr, cc]
        m = template.mean_shape[tri]
        src = m[0] + v[:, None] * (m[1] - m[0]) + u[:, None] * (m[2] - m[0])
        rows, cols = rr + y0, cc + x0
        if template.top > 0:                      # the part of the triangle outside the face region
            ok = src[:, 1] >= template.top - 0.5
            src, rows, cols = src[ok], rows[ok], cols[ok]
        srcs.append(src)
        rs.append(rows)
        cs.append(cols)
    if srcs:
        # a pixel on an edge two triangles share is listed twice; the warp is continuous there, so either
        # source position gives the same value
        rows, cols = np.concatenate(rs), np.concatenate(cs)
        out[rows, cols] = bilinear(timg, np.concatenate(srcs))
        covered[rows, cols] = True
    return out, covered


def feathered(mask: np.ndarray, sigma: float = 1.5) -> np.ndarray:
    """A soft version ``(h, w)`` in [0, 1] of a coverage mask: 1 well inside, falling to 0 at its edge, so a
    rendered face blends into the image it is drawn on without a seam.

    Parameters
    ----------
    mask : bool array ``(h, w)``
    sigma : float
        Sd in pixels of the Gaussian blur.

    Returns
    -------
    float32 array ``(h, w)``
        0 outside ``mask``.

    Examples
    --------
    >>> import numpy as np
    >>> mask = np.zeros((30, 30), bool)
    >>> mask[5:25, 5:25] = True
    >>> soft = feathered(mask)
    >>> float(soft[15, 15]), float(soft[0, 0]), bool(0 < soft[5, 15] < 1)
    (1.0, 0.0, True)
    """
    soft = _blurred(mask, sigma)
    return np.clip(2 * soft - 1, 0, 1) * mask


def _blurred(mask: np.ndarray, sigma: float) -> np.ndarray:
    """``scipy.ndimage.gaussian_filter(mask.astype(np.float32), sigma)`` where ``mask`` is true, in NumPy (the
    same kernel, 4 sd either side, edges reflected, float32 between the two passes, the symmetric kernel's
    sums in its order): the same values, without importing SciPy's image module for every rendered video.
    Computed over the mask's bounding box widened by the kernel (the values beyond are zeros, whose
    reflections are zeros), 0 elsewhere."""
    r = int(4.0 * sigma + 0.5)
    k = np.arange(-r, r + 1)
    wts = np.exp(-0.5 / sigma ** 2 * k.astype(np.float64) ** 2)
    wts /= wts.sum()
    out = np.zeros(mask.shape, dtype=np.float32)
    rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
    if not len(rows):
        return out
    box = (slice(max(rows[0] - r, 0), rows[-1] + r + 1), slice(max(cols[0] - r, 0), cols[-1] + r + 1))
    x = mask[box].astype(np.float64)
    for axis in (0, 1):
        n = x.shape[axis]
        p = np.pad(x, [(r, r) if a == axis else (0, 0) for a in (0, 1)], mode="symmetric")

        def at(j):
            return p[j:j + n] if axis == 0 else p[:, j:j + n]

        acc = wts[r] * at(r)
        for j in range(1, r + 1):
            acc = acc + wts[r + j] * (at(r + j) + at(r - j))
        x = acc.astype(np.float32).astype(np.float64)
    out[box] = x
    return out
