"""The lip-sync models shipped with vsynth: motion learnt from a real speaker, GRID s1, by default.

Two folders under ``reports/lipsync/models`` (:mod:`reports.lipsync.defaults` says which use runs which),
each a trained system on GRID speaker s1 (Cooke, Barker, Cunningham and Shao 2006; CC BY 4.0) and the
shape part only of its AAM (:meth:`common.aam.AAM.shape_only`): no appearance model, no face image, no plate.

- ``lipsync-grid-s1``: ``AUDIO_DNN_LA2`` (:data:`reports.systems.SYSTEMS`: the sound's log-mel frames to the
  AAM vector, 80 ms of lookahead), what ``vsynth lipsync`` and ``rhubarb`` use for a recording without a
  transcript, and ``vsynth lipsync --live`` (:mod:`reports.lipsync.live`);
- ``lipsync-grid-s1-text``: ``AUDIO_PH_DNN`` (the sound and the phones aligned to the transcript), what they
  use for a recording with one (where the transcript does not fit, both fall back on the first:
  :func:`reports.lipsync.timing.time_with_hint`).

``vsynth say`` keeps the built-in speaker, whose face it renders. Both are rebuilt by one command from the
GRID folder::

    make lipsync-model GRID=../shared/data/grid_s1
    # = python -m reports.lipsync.build ../shared/data/grid_s1 [--imported CORPUS] [-o reports/lipsync/models]

which imports the clips (``vsynth corpus import-grid``, into ``--work``, default a folder in the cache;
``--imported`` names a corpus imported before), trains each system of :data:`SHIPPED` at the fast preset
with seed 0 on the clips of :data:`reports.lipsync.recipe.SHIPPED_RECIPE` (the corpus's, perturbed copies
and the synthetic training voices: flite and espeak-ng must be installed; their AAM the corpus's, built
once), and writes each folder: ``model.npz``, the shape-only
``aam.npz``, ``system.json`` (their checksums, the corpus and its licence, the motion scale measured on
the corpus's validation split, and the lip-shape classifier fitted on its training split: both
:mod:`reports.lipsync.calibration`) and ``README.md`` (the credit).
The folders together must stay under :data:`MAX_BYTES`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from common.corpus import load_corpus
from common.corpus.grid import import_grid
from common.errors import VsynthError
from common.files import Cache, as_cache, atomic_write_text
from reports.lipsync.calibration import closure_detector, fit_lip_shapes, motion_scale
from reports.lipsync.defaults import MODELS_DIR, SOUND_DIR, TEXT_DIR
from reports.lipsync.recipe import SHIPPED_RECIPE, Recipe
from reports.lipsync.system import LipSyncSystem
from reports.model_folder import TrainedSystem, system_json, train, write_folder

SYSTEM, TEXT_SYSTEM, PRESET, SEED = "AUDIO_DNN_LA2", "AUDIO_PH_DNN", "fast", 0
SHIPPED = {SOUND_DIR.name: SYSTEM, TEXT_DIR.name: TEXT_SYSTEM}
"""Folder name -> the system trained into it."""
MAX_BYTES = 5_000_000
CREDIT = ("GRID audio-visual sentence corpus, speaker s1: M. Cooke, J. Barker, S. Cunningham and X. Shao (2006), "
          "An audio-visual corpus for speech perception and automatic speech recognition, JASA 120(5):2421-2424. "
          "Licence: Creative Commons Attribution 4.0 International (CC BY 4.0).")

README = """# vsynth's shipped lip-sync model: GRID speaker s1

`{system}` (vsynth's audio-to-motion system, fast preset, seed {seed}), trained on {n_train} clips of GRID
speaker s1{extra} and the shape part of their active appearance model: lip and jaw points only, no face
image, no appearance model. {role}

Made from: {credit}

The model is derived from that corpus and is shared under the same licence (CC BY 4.0): credit the GRID
corpus and its authors as above when you use or redistribute it. Rebuild it with
`make lipsync-model GRID=path/to/grid_s1` (see `reports/lipsync/build.py`).
"""


ROLES = {SYSTEM: "`vsynth lipsync` and `rhubarb` use it for a recording without a transcript when no `--model` "
                 "is given, and `vsynth lipsync --live` (its lookahead is 80 ms: see `reports/lipsync/live.py`). "
                 "Its `system.json` also holds the closure detector that closes the lips on m, b, p without a "
                 "transcript (`common/lipsync/closures.py`), learnt from the same clips.",
         TEXT_SYSTEM: "`vsynth lipsync` and `rhubarb` use it for a recording with a transcript (`--text-dir`, "
                      "`--dialogFile`) when no `--model` is given."}


def strip(model_dir, out, corpus, log=print, budget: int = MAX_BYTES, cache=None) -> Path:
    """Write the lip-sync folder ``out`` from the trained model folder ``model_dir``: its model, the shape
    part of its AAM, ``system.json`` with new checksums, the corpus's credit and the motion scale measured
    on ``corpus``'s validation split (:func:`~reports.lipsync.calibration.motion_scale`), the lip-shape
    classifier fitted on its training split, and ``README.md``; refused (nothing written) over ``budget``
    bytes."""
    system = LipSyncSystem.load(model_dir, runtime=False)
    system.aam.check_corpus(corpus)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    info = {**system.info, "corpus_path": "", "shipped": {"corpus": "GRID s1", "licence": "CC BY 4.0",
                                                          "credit": CREDIT, "aam": "shape part only"},
            "motion_scale": motion_scale(system, corpus, log=log, cache=cache)}
    info["lip_shapes"] = fit_lip_shapes(LipSyncSystem(TrainedSystem(info, system.model, system.aam)), corpus, log=log)
    if system.needs_audio and not system.needs_phones:       # on the clips it was trained on: the recipe's too
        recipe = Recipe.from_info(system.info.get("recipe"))
        info["closures"] = closure_detector(system, corpus, log=log, recipe=recipe, cache=cache)
    model = system.model                # where it checkpointed while training is no one else's business
    model.set_params(**{k: None for k in model.get_params(deep=True) if k.endswith("checkpoint_dir")})

    def small_enough(staged):
        size = sum(p.stat().st_size for p in staged.iterdir()) + 2000          # and the README
        if size > budget:
            raise VsynthError(f"{model_dir}: its lip-sync folder would take {size} bytes, over the {budget} left "
                              f"of the {MAX_BYTES} the shipped models may take together; nothing written")

    write_folder(out, model, system.aam.shape_only(), info, check=small_enough)
    seed = info.get("seed")
    role = ROLES.get(info["system"], "")
    recipe, n_train = Recipe.from_info(info.get("recipe")), info.get("train_utterances")
    extra = ""
    if recipe is not None and (recipe.voices or recipe.copies):
        n_train = len(corpus.split("train"))
        extra = (f", with {recipe.copies} perturbed cop{'y' if recipe.copies == 1 else 'ies'} of each (speed, a band, "
                 "a room, noise) and the same sentences spoken by " + ", ".join(recipe.voices) +
                 " (espeak-ng's and flite's voices, made here" + (", each perturbed too" if recipe.perturb_voices
                                                                  else "") +
                 "), the speaker's tracked motion time-warped onto them: "
                 f"{info.get('train_utterances')} clips in all (`reports/lipsync/recipe.py`)")
    atomic_write_text(out / "README.md", README.format(system=info["system"], role=role,
                                                       seed="0 (the estimators' default)" if seed is None else seed,
                                                       n_train=n_train, extra=extra, credit=CREDIT))
    log(f"wrote {out} ({sum(p.stat().st_size for p in out.iterdir() if p.is_file()) / 1e6:.2f} MB)")
    return out


def add_closures(folder, corpus, log=print, cache=None) -> Path:
    """Fit the closure detector of the lip-sync folder ``folder`` (a system on the sound alone) on ``corpus``
    (the one it was trained on: :func:`reports.lipsync.calibration.closure_detector`) and its recipe's clips
    (``cache`` holds their synthesis), and write it into its ``system.json``, the rest of the folder as it
    was."""
    folder = Path(folder)
    system = LipSyncSystem.load(folder)
    if not (system.needs_audio and not system.needs_phones):
        raise VsynthError(f"{folder}: {system.name} reads phones; a closure detector is for a system on the "
                          "sound alone")
    recipe = Recipe.from_info(system.info.get("recipe"))
    info = {**system.info, "closures": closure_detector(system, corpus, log=log, recipe=recipe, cache=cache)}
    atomic_write_text(folder / "system.json", system_json(info))
    log(f"wrote {folder / 'system.json'}")
    return folder


def build(grid_src, out=MODELS_DIR, imported=None, work=None, log=print, cache=None) -> list[Path]:
    """Import GRID s1 from ``grid_src`` (unless ``imported`` names a corpus imported before), train each
    shipped system on it (:data:`SHIPPED`), and write their lip-sync folders under ``out`` (:func:`strip`)."""
    work = Path(work) if work else as_cache(cache) / "shipped"
    corpus_dir = Path(imported) if imported else work / "grid_s1"
    if imported is None and not (corpus_dir / "corpus.json").is_file():
        log(f"importing {grid_src} into {corpus_dir} (about 5 minutes) ...")
        import_grid(grid_src, corpus_dir)
    done, budget = [], MAX_BYTES
    corpus = load_corpus(corpus_dir)
    recipe = SHIPPED_RECIPE
    for name, system in SHIPPED.items():
        model_dir = work / f"{system}-{PRESET}-seed{SEED}-{recipe.name()}"
        if not (model_dir / "system.json").is_file():       # (an interrupted training goes on from its checkpoint)
            train(system, corpus, PRESET, model_dir, log=log, seed=SEED, resume=True, cache=cache,
                  extend=recipe.extender(cache, log), params=recipe.params())
        folder = strip(model_dir, Path(out) / name, corpus, log, budget, cache)
        budget -= sum(p.stat().st_size for p in folder.iterdir() if p.is_file())
        done.append(folder)
    return done


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m reports.lipsync.build",
                                description="Rebuild vsynth's shipped lip-sync models from GRID speaker s1.")
    p.add_argument("grid", nargs="?", help="the GRID s1 folder (../shared/data/grid_s1)")
    p.add_argument("-o", "--out", type=Path, default=MODELS_DIR, help="where the model folders go (with "
                                                                     "--from-model: the folder itself)")
    p.add_argument("--imported", type=Path, help="a corpus imported from it before (vsynth corpus import-grid)")
    p.add_argument("--work", type=Path, help="where the import and the trained model go (default: the cache)")
    p.add_argument("--from-model", type=Path, help="strip this trained system's folder into -o instead of training "
                                                      "(with --imported, the corpus it was trained on)")
    p.add_argument("--add-closures", type=Path, metavar="FOLDER", help="fit only the closure detector of this lip-sync "
                   "folder (with --imported, the corpus it was trained on), the rest as it is")
    args = p.parse_args(argv)
    if args.add_closures:
        if not args.imported:
            p.error("--add-closures needs --imported CORPUS, the corpus the folder was trained on")
        try:
            add_closures(args.add_closures, load_corpus(args.imported), cache=Cache.from_env())
        except VsynthError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        return 0
    if not args.from_model and not args.grid and not args.imported:
        p.error("give the GRID s1 folder (or --imported CORPUS, or --from-model MODEL_DIR)")
    try:
        if args.from_model:
            if args.out == MODELS_DIR or not args.imported:
                p.error("--from-model needs -o, the model folder to write (e.g. "
                        "reports/lipsync/models/lipsync-grid-s1), and --imported CORPUS, the corpus it was "
                        "trained on (its validation split sets the motion scale)")
            strip(args.from_model, args.out, load_corpus(args.imported), cache=Cache.from_env())
        else:
            build(args.grid, args.out, args.imported, args.work, cache=Cache.from_env())
    except VsynthError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
