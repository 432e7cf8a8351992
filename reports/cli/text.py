"""The text commands: ``vsynth frontend`` (the front end's analysis of text) and ``vsynth questions``."""

from __future__ import annotations

import json
import sys

from common.errors import VsynthError


def _frontend_table(utt) -> str:
    fps = utt.fps
    par = utt.parents
    rows = [f"utterance {utt.id}: {utt.n_frames} frames at {fps:g} fps ({utt.duration:.3f} s), "
            f"{len(utt.phrases)} phrase(s), {len(utt.words)} word(s), {len(utt.syllables)} syllable(s), "
            f"{len(utt.phones)} phones",
            f"{'phrase':>6} {'word':<14} {'syl':>3} {'str':>3} {'phone':<5} {'frames':>9} {'start s':>8} "
            f"{'end s':>8}"]
    for i, p in enumerate(utt.phones):
        w, s, ph = par["word"][i], par["syllable"][i], par["phrase"][i]
        word = utt.words[w].label if w >= 0 else "-"
        syl = str(s + 1) if s >= 0 else "-"
        stress = str(utt.syllables[s].stress) if s >= 0 else "-"
        phrase = f"{ph + 1}" if ph >= 0 else "-"
        first_in_word = w >= 0 and utt.words[w].start == p.start
        first_in_syl = s >= 0 and utt.syllables[s].start == p.start
        rows.append(f"{phrase:>6} {word if first_in_word else '':<14} {syl if first_in_syl else '':>3} "
                    f"{stress if first_in_syl else '':>3} {p.label + ('' if p.stress is None else str(p.stress)):<5} "
                    f"{p.start:>4}-{p.end:<4} {p.start / fps:8.3f} {p.end / fps:8.3f}")
    for k, phr in enumerate(utt.phrases):
        rows.append(f"phrase {k + 1}: frames {phr.start}-{phr.end}, ends with a {phr.label} break")
    return "\n".join(rows)


def _frontend_json(utt) -> str:
    def tier(ivs):
        return [{"label": iv.label, "start": iv.start, "end": iv.end,
                 **({"stress": iv.stress} if iv.stress is not None else {})} for iv in ivs]
    return json.dumps({"id": utt.id, "fps": utt.fps, "n_frames": utt.n_frames, "text": utt.text,
                       "phrases": tier(utt.phrases), "words": tier(utt.words),
                       "syllables": tier(utt.syllables), "phones": tier(utt.phones)}, indent=1)


def read_stdin_text() -> str:
    """Standard input as UTF-8 text; any other encoding is refused with the offending byte's position (guessing
    an encoding would silently drop or change letters)."""
    data = sys.stdin.buffer.read()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise VsynthError(f"standard input is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
                          f"convert it first, e.g. iconv -f latin1 -t utf-8") from None


def cmd_frontend(args) -> int:
    from common.labels import atomic_write_text, format_htk, format_hts, format_textgrid
    from common.text.frontend import FrontEnd

    text = args.text if args.text != "-" else read_stdin_text()
    utt = FrontEnd(fps=args.fps)(text, id=args.id)
    fmt = {"table": _frontend_table, "json": _frontend_json, "textgrid": format_textgrid,
           "hts": format_hts, "htk": format_htk}[args.format]
    out = fmt(utt)
    if args.output:
        atomic_write_text(args.output, out if out.endswith("\n") else out + "\n")
        print(f"wrote {args.format} to {args.output}")
    else:
        print(out.rstrip("\n"))
    return 0


def cmd_questions(args) -> int:
    from common.labels import atomic_write_text, question_file, questions

    text = question_file()
    if args.output:
        atomic_write_text(args.output, text)
        print(f"wrote {len(questions())} questions to {args.output}")
    else:
        sys.stdout.write(text)
    return 0


def add_parsers(sub) -> None:
    f = sub.add_parser("frontend", help="text -> phones with stress, syllables, words, phrases, frame times",
                       description="Run the text front end and print (or write) the timed structure.")
    f.add_argument("text", help='the text to analyse ("-" reads standard input)')
    f.add_argument("--fps", type=float, default=29.97, help="frame rate of the output grid (default 29.97)")
    f.add_argument("--format", choices=["table", "json", "textgrid", "hts", "htk"], default="table")
    f.add_argument("--id", default="utt", help="utterance id (default utt)")
    f.add_argument("-o", "--output", help="write to this file instead of standard output")
    f.set_defaults(func=cmd_frontend)
    q = sub.add_parser("questions", help="write the HTS question file (57 classes x 5 positions, positions)")
    q.add_argument("-o", "--output", help="file to write (default: standard output)")
    q.set_defaults(func=cmd_questions)
