"""Live lip-sync on GRID test clips: accuracy against the lookahead, latency, CPU and drift at real speed.

    python bench/live_grid.py CORPUS_DIR OFFLINE_MODEL LIVE_MODEL [LIVE_MODEL ...] [--realtime S] [--drift S]

CORPUS_DIR: GRID s1 imported (``vsynth corpus import-grid``); OFFLINE_MODEL: the batch AUDIO_DNN (e.g. the
shipped ``reports/lipsync/models/lipsync-grid-s1``); LIVE_MODELs: systems on the sound with a bounded lookahead
(``vsynth train AUDIO_DNN_LA2 --corpus CORPUS_DIR -o DIR``), the first of them the one the timing parts use.

1. Accuracy (every clip of the test split, each streamed in 20 ms chunks through
   :class:`reports.lipsync.live.LiveLipSync`, as fast as it goes): the predicted lip aperture (inner-lip gap over mouth
   width) against the clip's tracked landmarks, Pearson r per clip, mean over clips; the offline model the
   same way, once offline (``system.predict``) and once live (the two must agree); each live model against the
   offline one paired over the same clips (Wilcoxon signed-rank, :func:`common.stats.directional`): what its
   shorter lookahead costs.
2. Latency, CPU (``--realtime S`` seconds of test clips back to back, fed at real speed in 20 ms chunks by a
   thread, as a microphone delivers them): for each frame, from the moment the sound at its start was heard
   (its time on the wall clock of the feed) to the frame's emission, in three parts that add up to it: the
   frame and its lookahead (by design ``ready - time``: the rest of the frame, ``lookahead`` frames and half a
   25 ms window), the chunk (the last sample needed waits for its 20 ms chunk to be delivered) and the
   computing (features, mapper and outputs, from that chunk's delivery to the frame's emission).
   CPU: the process's CPU time over the wall time of the stream, as a share of one core.
   With ``--streams N``, N such streams at once in N processes (the same clips, each its own model), each's
   p95 latency and CPU share: how many streams this machine holds.
3. Drift (``--drift S`` seconds, default 600: the test clips repeated to fill it, at real speed): each frame's
   emission time minus its time on the audio clock, at the start and at the end of the stream; the spread must
   stay within one frame.

Without arguments (``make bench``) it says what it needs and returns.
"""

import argparse
import sys
import threading
import time

import numpy as np

CHUNK = 320              # 20 ms at 16 kHz


def _aperture_r(system, track, real_ap):
    from common.lipsync.geometry import lip_aperture

    ap = lip_aperture(system.points(track), system.groups)
    m = min(len(ap), len(real_ap))
    return float(np.corrcoef(ap[:m], real_ap[:m])[0, 1])


def _live_track(system, samples):
    from reports.lipsync.live import LiveLipSync

    live = LiveLipSync(system, lips=False, aam=True)
    frames = []
    for a in range(0, len(samples), CHUNK):
        frames += live.push(samples[a:a + CHUNK])
    frames += live.finish()
    return np.array([f["aam"] for f in frames], np.float32)


def accuracy(corpus, offline, lives):
    from common.lipsync.geometry import lip_aperture
    from common.stats import directional
    from reports.lipsync.timing import time_sound

    ids = corpus.split("test")
    r = {"offline": [], "offline_live": [], **{s.path.name: [] for s in lives}}
    lookahead = {}
    for uid in ids:
        samples = corpus.audio(uid)
        real_ap = lip_aperture(corpus.landmarks(uid), corpus.info.landmark_groups)
        utt = time_sound(samples, offline, None, uid, id=uid).utterance
        r["offline"].append(_aperture_r(offline, offline.predict([utt])[0], real_ap))
        r["offline_live"].append(_aperture_r(offline, _live_track(offline, samples), real_ap))
        for s in lives:
            r[s.path.name].append(_aperture_r(s, _live_track(s, samples), real_ap))
    from reports.lipsync.live import LiveLipSync

    print(f"1. accuracy: aperture r against the tracked lips, {len(ids)} GRID test clips, per clip then the mean")
    print(f"   {offline.name} ({offline.path.name}) offline {np.mean(r['offline']):.3f}, the same model live "
          f"{np.mean(r['offline_live']):.3f} (largest per-clip difference "
          f"{np.max(np.abs(np.subtract(r['offline'], r['offline_live']))):.4f}); lookahead "
          f"{1000 * LiveLipSync(offline).lookahead_s:.0f} ms")
    for s in lives:
        la = LiveLipSync(s).lookahead_s
        lookahead[s.path.name] = la
        d = directional(r[s.path.name], r["offline"], what=s.path.name)
        print(f"   {s.name} ({s.path.name}) lookahead {1000 * la:.0f} ms: r {np.mean(r[s.path.name]):.3f} "
              f"(median {np.median(r[s.path.name]):.3f}, {np.mean(np.array(r[s.path.name]) >= 0.82) * 100:.0f}% of "
              f"clips >= 0.82); minus offline {d['effect']:+.3f} [{d['ci'][0]:+.3f}, {d['ci'][1]:+.3f}], Wilcoxon p "
              f"{d['p']:.2g}")
    return r


def _feeder(samples, q_put, t0):
    """Releases 20 ms chunks at real speed from wall time ``t0``: ``(chunk, release time)``."""
    for a in range(0, len(samples), CHUNK):
        b = min(a + CHUNK, len(samples))
        wait = t0 + b / 16000 - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        q_put((samples[a:b], time.perf_counter()))
    q_put(None)


def realtime(system, samples, label):
    """Stream ``samples`` at real speed; returns per-frame (time, ready, emitted at, chunk release times)."""
    import queue

    from reports.lipsync.live import LiveLipSync

    live = LiveLipSync(system)
    q = queue.Queue()
    t0 = time.perf_counter() + 0.05
    feeder = threading.Thread(target=_feeder, args=(samples, q.put, t0), daemon=True)
    cpu0 = time.process_time()
    feeder.start()
    released, rows, n = [], [], 0
    while True:
        item = q.get()
        if item is None:
            break
        chunk, at = item
        n += len(chunk)
        released.append((n, at))
        for f in live.push(chunk):
            rows.append((f["frame"], f["time"], f["ready"], time.perf_counter()))
    wall = time.perf_counter() - t0
    cpu = time.process_time() - cpu0
    feeder.join()
    rows = np.array(rows)
    ends = np.array([e for e, _ in released])
    at = np.array([a for _, a in released])
    # the chunk that made each frame final: the first to end at or after the frame's 'ready' sample
    final = np.minimum(np.searchsorted(ends, np.round(rows[:, 2] * 16000) - 1, side="right"), len(at) - 1)
    total = rows[:, 3] - (t0 + rows[:, 1])    # from the sound at the frame's start (wall clock) to the emission
    design = rows[:, 2] - rows[:, 1]          # the frame and its lookahead, on the audio clock
    chunk_wait = at[final] - (t0 + rows[:, 2])  # the rest of the chunk holding the last sample needed
    compute = rows[:, 3] - at[final]
    lag = rows[:, 3] - t0 - rows[:, 1]
    return {"total": total, "chunk": chunk_wait, "design": design, "compute": compute, "cpu": cpu / wall,
            "lag": lag, "times": rows[:, 1], "label": label, "lookahead": live.lookahead_s, "seconds": wall}


def _one_stream(args):
    corpus_dir, model_dir, seconds = args
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    from common.corpus import load_corpus
    from reports.lipsync.system import LipSyncSystem

    rt = realtime(LipSyncSystem.load(model_dir), _clips(load_corpus(corpus_dir), seconds), str(model_dir))
    return float(np.percentile(rt["total"], 95)), float(np.percentile(rt["compute"], 95)), rt["cpu"]


def _clips(corpus, seconds):
    ids = corpus.split("test")
    out, total, k = [], 0, 0
    while total < seconds * 16000:
        a = corpus.audio(ids[k % len(ids)])
        out.append(a)
        total += len(a)
        k += 1
    return np.concatenate(out)[: int(seconds * 16000)]


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) < 3:
        print("live_grid: skipped; give CORPUS_DIR OFFLINE_MODEL LIVE_MODEL... (see the docstring)")
        return None
    p = argparse.ArgumentParser(prog="bench/live_grid.py")
    p.add_argument("corpus")
    p.add_argument("offline")
    p.add_argument("live", nargs="+")
    p.add_argument("--realtime", type=float, default=60.0)
    p.add_argument("--drift", type=float, default=600.0)
    p.add_argument("--skip-accuracy", action="store_true")
    p.add_argument("--streams", type=int, default=1, help="also run this many real-speed streams at once")
    args = p.parse_args(argv)
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    threadpool_limits(1)                     # as vsynth lipsync --live does
    from common.corpus import load_corpus
    from reports.lipsync.system import LipSyncSystem

    corpus = load_corpus(args.corpus)
    offline = LipSyncSystem.load(args.offline)
    lives = [LipSyncSystem.load(m) for m in args.live]
    out = {}
    if not args.skip_accuracy:
        out["accuracy"] = accuracy(corpus, offline, lives)
    if args.realtime > 0:
        rt = realtime(lives[0], _clips(corpus, args.realtime), lives[0].path.name)
        out["realtime"] = rt
        q = lambda v: f"p50 {1000 * np.median(v):.0f} / p95 {1000 * np.percentile(v, 95):.0f} ms"  # noqa: E731
        print(f"2. {rt['label']} at real speed, {rt['seconds']:.0f} s of GRID test clips in 20 ms chunks: latency from "
              f"the sound's arrival to its frame {q(rt['total'])}; parts: chunk {q(rt['chunk'])}, frame + lookahead "
              f"{q(rt['design'])} (lookahead {1000 * rt['lookahead']:.0f} ms), computing {q(rt['compute'])}; CPU "
              f"{100 * rt['cpu']:.1f}% of one core (about {int(1 / max(rt['cpu'], 1e-6))} such streams per core)")
    if args.streams > 1 and args.realtime > 0:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(args.streams) as pool:
            res = list(pool.map(_one_stream, [(args.corpus, args.live[0], args.realtime)] * args.streams))
        out["streams"] = res
        print(f"2b. {args.streams} streams at once ({args.realtime:.0f} s each, one process each): latency p95 "
              + ", ".join(f"{1000 * t:.0f}" for t, _, _ in res) + " ms; computing p95 "
              + ", ".join(f"{1000 * c:.0f}" for _, c, _ in res) + " ms; CPU "
              + ", ".join(f"{100 * u:.1f}%" for _, _, u in res) + " of one core each")
    if args.drift > 0:
        dr = realtime(lives[0], _clips(corpus, args.drift), lives[0].path.name)
        out["drift"] = dr
        lag, t = dr["lag"], dr["times"]
        head, tail = lag[t < 60], lag[t >= t[-1] - 60]
        slope = np.polyfit(t, lag, 1)[0]
        print(f"3. drift over {dr['seconds']:.0f} s at real speed: emission minus audio-clock time, first minute "
              f"median {1000 * np.median(head):.1f} ms, last minute {1000 * np.median(tail):.1f} ms (slope "
              f"{1e3 * slope * 60:.2f} ms per minute); spread p0.1-p99.9 "
              f"{1000 * (np.percentile(lag, 99.9) - np.percentile(lag, 0.1)):.1f} ms against one frame, "
              f"{1000 / lives[0].fps:.0f} ms; CPU {100 * dr['cpu']:.1f}% of one core")
    return out


if __name__ == "__main__":
    main()
