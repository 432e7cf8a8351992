"""Reading AAM files of the first format (``vsynth-aam`` v1), which :meth:`common.aam.AAM.load` still accepts."""

from __future__ import annotations

import numpy as np

from ..errors import ModelFileError


def load_format1(cls, path, cfg, arrays):
    """An AAM of the first file format (``vsynth-aam`` v1, before :mod:`common.persist`), as ``cls``.

    The model is made with its ``variance`` and ``template_width``, similarity head pose, the hull face region and
    no appearance smoothing; as v1 files hold no plate, its neutral face sits in the middle of a flat frame at the
    template's scale. It has no pose regression or photometric normalisation.

    Parameters
    ----------
    cls : type
        :class:`common.aam.AAM` (or a subclass).
    path : str or Path
        The file, for the error message.
    cfg : dict
        The file's configuration: ``format_version``, ``variance``, ``template_width``, ``image_size``,
        ``template_size``, ``n_points``, ``landmark_groups``, ``channels``, ``t_scale``, ``shape_weight``,
        ``dims`` and ``corpus``.
    arrays : dict of str to array
        The file's arrays: ``shape_*``, ``align_mean``, ``comb_*``, ``template_mean`` and ``t_offset`` as
        :meth:`common.aam.AAM.load` reads them today, the ``mouth_*`` and ``jaw_*`` appearance ``mean``,
        ``components`` and ``var``, and ``ref_mean`` where the model has reference points.

    Returns
    -------
    cls
        The fitted model.

    Raises
    ------
    ModelFileError
        If ``cfg["format_version"]`` is not 1.

    Examples
    --------
    :meth:`common.aam.AAM.load` calls it for a file whose ``format`` is ``vsynth-aam``; no file of format 1
    is made here (this vsynth writes none), so the load is not run:

    >>> from common.aam import AAM
    >>> aam = AAM.load("lips-v1.npz")                         # doctest: +SKIP
    >>> try:
    ...     load_format1(AAM, "lips-v2.npz", {"format": "vsynth-aam", "format_version": 2}, {})
    ... except ValueError as exc:                                # a ModelFileError
    ...     print(exc)
    lips-v2.npz: AAM format vsynth-aam v2; this vsynth reads v1 and its own; rebuild it with 'vsynth aam build'
    """
    if cfg.get("format_version") != 1:
        raise ModelFileError(f"{path}: AAM format vsynth-aam v{cfg.get('format_version')}; this vsynth reads "
                             f"v1 and its own; rebuild it with 'vsynth aam build'")
    m = cls(variance=cfg["variance"], template_width=cfg["template_width"], head_pose="similarity",
            face_region="hull", appearance_sigma=0.0)
    w, h = cfg["image_size"]
    tsize = np.array(cfg["template_size"], float)
    m._set_state({**arrays, **{k: cfg[k] for k in ("n_points", "landmark_groups", "image_size", "channels",
                                                     "t_scale", "shape_weight", "dims", "corpus")},
                  "head_pose": "similarity", "template_size": cfg["template_size"], "template_top": 0.0,
                  "source_scale": 1.0, "explained": {}, "decoder": None, "plate": None,
                  "ref_mean": arrays.get("ref_mean"),
                  # no plate: the neutral face sits in the middle of a flat frame at the template's scale
                  "plate_pose": [np.ones(1), np.eye(2)[None], (tsize / 2 - [w / 2, h / 2])[None]],
                  "app": {n: [arrays[f"{n}_mean"], arrays[f"{n}_components"], arrays[f"{n}_var"]]
                          for n in ("mouth", "jaw")}})
    return m
