"""The face-model commands: ``vsynth aam build | eval | render`` and ``vsynth dv fit | stats``."""

from __future__ import annotations

from common.audio import RATE
from common.errors import VsynthError
from common.files import writable


def cmd_aam_build(args) -> int:
    import resource
    import time

    from common.aam import AAM, corpus_clips
    from common.corpus import load_corpus

    if not 0 < args.variance <= 1:
        raise VsynthError(f"--variance is the fraction of variance kept, in (0, 1]; got {args.variance}")
    if args.template_width < 16:
        raise VsynthError(f"--template-width must be at least 16 pixels, got {args.template_width}")
    writable(args.output)
    corpus = load_corpus(args.corpus, args.cache)
    ids = corpus.split("train")
    print(f"building the AAM from {len(ids)} training utterances of {corpus.info.name} ...", flush=True)
    t0 = time.perf_counter()
    aam = AAM(variance=args.variance, template_width=args.template_width, head_pose=args.pose,
              photometric=args.photometric).fit(
        corpus_clips(corpus, ids), landmark_groups=corpus.info.landmark_groups, corpus_name=corpus.info.name,
        fps=corpus.info.fps)
    aam.save(args.output)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"built in {time.perf_counter() - t0:.1f} s (peak memory {peak:.0f} MB); pose removal: {aam.head_pose_}; "
          f"light normalisation: {aam.photometric_}; "
          f"dimensions kept at {args.variance:.0%}: " + ", ".join(f"{k} {aam.dims_[k]}"
                                                              for k in ("shape", "mouth", "jaw", "combined")))
    print(f"wrote {args.output}")
    return 0


def cmd_aam_eval(args) -> int:
    from common.aam import AAM
    from common.aam.evaluate import evaluate
    from common.corpus import load_corpus

    aam = AAM.load(args.model)
    r = evaluate(aam, load_corpus(args.corpus, args.cache), args.split, args.max_utterances, args.fit)
    print("dimensions: " + ", ".join(f"{k} {r['dims'][k]}" for k in ("shape", "mouth", "jaw", "combined")))
    print(f"{args.split}: {r['utterances']} utterances, {r['frames']} frames")
    print(f"shape reconstruction RMS error {r['shape_rms_px']:.3f} px; appearance PSNR "
          f"{r['appearance_psnr_db']:.2f} dB; projection {r['project_fps']:.0f} frames/s")
    if "combined_first5" in r["explained"]:
        print(f"pose removal: {r['pose']}; light normalisation: {r['photometric']}; the first 5 combined dimensions hold "
              f"{r['explained']['combined_first5']:.1%} of the combined variance")
    for name in ("aperture", "yaw", "pitch", "roll"):
        if f"r_{name}" in r:
            print(f"r of dimensions 1-5 with {name + (' proxy' if name != 'aperture' else ''):<12}: "
                  + " ".join(f"{x:+.2f}" for x in r[f"r_{name}"]))
    print("between-clip share of dimensions 1-5 : " + " ".join(f"{x:.2f}" for x in r["between_clip"])
          + "  (variance of the per-clip means over the total)")
    if "fit_rms_px" in r:
        print(f"fitting without landmarks ({r['fit_frames']} frames, each from the previous fit): landmark RMS error "
              f"{r['fit_rms_px']:.2f} px, {r['fit_fps']:.1f} frames/s")
    return 0


def cmd_aam_render(args) -> int:
    from common.aam import AAM
    from common.aam.evaluate import side_by_side
    from common.corpus import load_corpus
    from common.video import write_video

    corpus = load_corpus(args.corpus, args.cache)
    aam = AAM.load(args.model)
    frames = side_by_side(aam, corpus, args.utt)
    audio = corpus.audio(args.utt)
    write_video(args.output, frames, corpus.info.fps, audio=(audio, RATE) if audio is not None else None)
    print(f"wrote {args.output} ({len(frames)} frames: original | reconstruction)")
    return 0


def _aam_tracks(aam, corpus, ids, cache):
    """AAM tracks of ``ids`` in order, through the main job's cache."""
    from common.corpus.cache import corpus_tracks

    tracks = corpus_tracks(corpus, aam, ids, cache=cache)
    return [tracks[u] for u in ids]


def cmd_dv_fit(args) -> int:
    import time

    from common.aam import AAM
    from common.corpus import load_corpus
    from common.visemes.dynamic import DynamicVisemes

    if args.classes < 2:
        raise VsynthError(f"--classes must be at least 2, got {args.classes}")
    writable(args.output)
    corpus = load_corpus(args.corpus, args.cache)
    aam = AAM.load(args.aam)
    aam.check_corpus(corpus)
    ids = corpus.split("train")
    t0 = time.perf_counter()
    tracks = _aam_tracks(aam, corpus, ids, args.cache)
    inv = DynamicVisemes(n_classes=args.classes).fit(tracks)
    inv.save(args.output)
    print(f"clustered {len(inv.train_vectors_)} gestures of {len(ids)} training utterances into {args.classes} "
          f"dynamic visemes in {time.perf_counter() - t0:.1f} s; wrote {args.output}")
    return 0


def cmd_dv_stats(args) -> int:
    from common.aam import AAM
    from common.corpus import load_corpus
    from common.visemes.dynamic import DynamicVisemes
    from common.visemes.measures import noise_stability, resynthesis_corr, stats

    corpus = load_corpus(args.corpus, args.cache)
    inv = DynamicVisemes.load(args.model)
    aam = AAM.load(args.aam)
    aam.check_corpus(corpus)
    ids = corpus.split(args.split)
    tracks = _aam_tracks(aam, corpus, ids, args.cache)
    s = stats(inv, corpus.utterances(args.split), tracks)
    print(f"{args.split}: {s['gestures']} gestures; mean DV {s['mean_dv_ms']:.0f} ms against mean phone "
          f"{s['mean_phone_ms']:.0f} ms (paper: 183 / 84); {s['phones_per_dv']:.2f} phones per DV; "
          f"{s['classes_for_90pct']} of {inv.n_classes} classes hold 90% of gestures ({s['classes_used']} used)")
    print(f"leave-one-out relabelling of training gestures (V={inv.n_classes}): "
          f"{inv.leave_one_out_agreement():.3f} agree with their own class")
    print(f"resynthesis from class means: Corr {resynthesis_corr(inv, tracks):.3f} (first 5 AAM dimensions)")
    if args.sweep:
        train_tracks = _aam_tracks(aam, corpus, corpus.split("train"), args.cache)
        for V in (int(v) for v in args.sweep.split(",")):
            other = DynamicVisemes(**{**inv.get_params(), "n_classes": V}).fit(train_tracks)
            print(f"  V={V:4d}: leave-one-out agreement {other.leave_one_out_agreement():.3f}, resynthesis Corr "
                  f"{resynthesis_corr(other, tracks):.3f}")
    if args.noise:
        val = corpus.split("val")[: args.noise_utterances]
        print(f"stability: {noise_stability(inv, aam, corpus, val, args.noise):.3f} of the frames of {len(val)} "
              f"validation clips keep their DV label under {args.noise} px landmark noise")
    return 0


def add_parsers(sub) -> None:
    a = sub.add_parser("aam", help="build, evaluate and render active appearance models")
    asub = a.add_subparsers(dest="aam_command", required=True)
    b = asub.add_parser("build", help="build an AAM from a corpus's training split")
    b.add_argument("corpus", help="corpus folder or 'builtin'")
    b.add_argument("-o", "--output", required=True, help="model file (.npz)")
    b.add_argument("--variance", type=float, default=0.98, help="variance kept by each PCA (default 0.98)")
    b.add_argument("--template-width", type=int, default=80, help="template width in pixels (default 80)")
    b.add_argument("--pose", default="auto", choices=["auto", "similarity", "regression"],
                   help="head-pose removal: similarity (image plane only, the paper's), regression (out-of-plane "
                        "pose read from the reference points), auto (regression where there are reference points)")
    b.add_argument("--photometric", default="auto", choices=["auto", "cootes", "none"],
                   help="light normalisation of each frame (a gain and offset measured on the skin, Cootes et al. "
                        "2001): auto (on for real video, where the pose regression is used), cootes, none")
    b.set_defaults(func=cmd_aam_build)
    e = asub.add_parser("eval", help="dimensions and reconstruction errors on a split")
    e.add_argument("model")
    e.add_argument("corpus")
    e.add_argument("--split", default="test", choices=["train", "val", "test", "all"])
    e.add_argument("--max-utterances", type=int)
    e.add_argument("--fit", type=int, default=0, metavar="N", help="also fit N clips without landmarks")
    e.set_defaults(func=cmd_aam_eval)
    r = asub.add_parser("render", help="original | reconstruction video of one utterance")
    r.add_argument("model")
    r.add_argument("corpus")
    r.add_argument("utt")
    r.add_argument("-o", "--output", required=True)
    r.set_defaults(func=cmd_aam_render)
    d = sub.add_parser("dv", help="fit and describe dynamic-viseme inventories")
    dsub = d.add_subparsers(dest="dv_command", required=True)
    f = dsub.add_parser("fit", help="segment the training AAM tracks into gestures and cluster them")
    f.add_argument("corpus")
    f.add_argument("aam", help="AAM model of that corpus")
    f.add_argument("-o", "--output", required=True)
    f.add_argument("--classes", type=int, default=160, help="V, the number of dynamic visemes (default 160)")
    f.set_defaults(func=cmd_dv_fit)
    s_ = dsub.add_parser("stats", help="gesture statistics, separability, resynthesis, stability")
    s_.add_argument("model")
    s_.add_argument("corpus")
    s_.add_argument("--aam", required=True)
    s_.add_argument("--split", default="train", choices=["train", "val", "test", "all"])
    s_.add_argument("--sweep", help="refit with these V values, e.g. 20,40,80,160,200")
    s_.add_argument("--noise", type=float, default=0.0, help="landmark noise (px) for the stability check")
    s_.add_argument("--noise-utterances", type=int, default=20)
    s_.set_defaults(func=cmd_dv_stats)
