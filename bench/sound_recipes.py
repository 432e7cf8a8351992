"""Which training recipe makes the sound model hear voices it never trained on: each recipe trained, then
measured by ``bench/unseen_voices.py`` on GRID s1's test clips and on the voices no recipe trains on
(:data:`reports.lipsync.recipe.HELD_OUT`), paired against the first recipe over the same clips.

    python bench/sound_recipes.py GRID_CORPUS --reference DNN_PH_DIR --work DIR
                                  [--recipes base,norm,copies,voices,both] [--base SHIPPED_DIR]
                                  [--system AUDIO_DNN_LA2] [--n 30] [--seed 0]

Recipes (:class:`reports.lipsync.recipe.Recipe`): ``base`` the corpus's clips alone (the training before
issue #41; ``--base`` measures a folder trained so, e.g. the shipped one, instead of training it), ``norm``
the same clips with the sound's running normalisation (``normalise="running"``), ``copies`` two perturbed
copies of each clip, ``voices`` the synthetic training voices (:data:`reports.lipsync.recipe.TRAIN_VOICES`)
time-warped onto the speaker's motion with running normalisation, ``both`` one copy and the voices, each
voice clip perturbed too, running normalisation (:data:`reports.lipsync.recipe.SHIPPED_RECIPE`). Each is
trained at the fast preset with seed ``--seed`` (0) into ``WORK/RECIPE`` (kept: a second run measures again without
training), stopping early on the validation split extended the same way, then calibrated as the shipped
folders are (:func:`reports.lipsync.build.strip`: motion scale, lip shapes, the closure detector on the
recipe's clips too) into ``WORK/RECIPE-lipsync``, which is measured. The transcript-and-sound model
measured beside each is the shipped one unless ``WORK/RECIPE-text`` holds one.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from types import SimpleNamespace

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))


def recipes():
    from reports.lipsync.recipe import TRAIN_VOICES, Recipe

    return {"base": Recipe(), "norm": Recipe(normalise="running"), "copies": Recipe(copies=2),
            "voices": Recipe(voices=TRAIN_VOICES, normalise="running"),
            "both": Recipe(voices=TRAIN_VOICES, copies=1, perturb_voices=True, normalise="running")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("corpus")
    ap.add_argument("--reference", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--recipes", default="base,copies,voices,both")
    ap.add_argument("--system", default="AUDIO_DNN_LA2")
    ap.add_argument("--n", default="30")
    ap.add_argument("--seed", type=int, default=0, help="the training seed (mapper initialisation and data order; the "
                                                          "recipes' data are drawn from their own seed, 0)")
    ap.add_argument("--base", help="a model folder trained on the base recipe (e.g. the shipped one) to measure "
                                   "as base instead of training it")
    args = ap.parse_args(argv)

    import unseen_voices

    from common.corpus import load_corpus
    from common.files import Cache
    from reports.lipsync.build import strip
    from reports.lipsync.recipe import HELD_OUT
    from reports.model_folder import is_model_folder, train

    cache = Cache.from_env()
    corpus = load_corpus(args.corpus)
    work = Path(args.work)
    chosen = args.recipes.split(",")
    measured = {}
    for name in chosen:
        recipe = recipes()[name]
        folder = work / name
        if not is_model_folder(folder):
            if name == "base" and args.base:
                folder = Path(args.base)
            else:
                train(args.system, corpus, preset="fast", seed=args.seed, out=folder, cache=cache,
                      extend=recipe.extender(cache) if name != "base" else None, params=recipe.params())
        if not (name == "base" and args.base):
            lipsync = work / f"{name}-lipsync"        # calibrated as the shipped folders are: motion scale, shapes,
            if not is_model_folder(lipsync):         # the closure detector (on the recipe's clips too)
                strip(folder, lipsync, corpus, cache=cache, budget=10 ** 9)
            folder = lipsync
        text = work / f"{name}-text"
        ns = SimpleNamespace(corpus=args.corpus, reference=args.reference, voices=",".join(("grid",) + HELD_OUT),
                             split="test", n=args.n, model=str(folder),
                             text_model=str(text) if is_model_folder(text) else None, clips=None,
                             out=str(work / f"{name}-measured"),
                             baseline=str(work / f"{chosen[0]}-measured" / "clips.json") if name != chosen[0] else None)
        print(f"== {name}: {json.dumps(recipe.info())}", flush=True)
        measured[name] = unseen_voices.run(ns)
    return 0


if __name__ == "__main__":
    sys.exit(main())
