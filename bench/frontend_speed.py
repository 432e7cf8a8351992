"""Front-end throughput: words per second from raw text to a timed Utterance, and label I/O speed."""

import time

from common.labels import format_hts, format_textgrid, parse_hts, parse_textgrid
from common.labels.textgrid import textgrid_to_utterance
from common.text.frontend import FrontEnd

TEXT = ("On 21st March 1999, Dr. Smith paid $3.50 for seven strange birds; nobody knew why. "
        "Stretch your arms towards the bright yellow window, and smile! ")


def main():
    fe = FrontEnd()
    fe("warm up")
    text = TEXT * 200
    t0 = time.perf_counter()
    utt = fe(text)
    dt = time.perf_counter() - t0
    print(f"frontend: {len(utt.words)} words, {len(utt.phones)} phones in {dt:.2f} s "
          f"({len(utt.words) / dt:.0f} words/s)")
    t0 = time.perf_counter()
    tg = format_textgrid(utt)
    textgrid_to_utterance(parse_textgrid(tg), utt.fps, utt.id, "<mem>")
    t_tg = time.perf_counter() - t0
    t0 = time.perf_counter()
    parse_hts(format_hts(utt), utt.fps, utt.id)
    t_hts = time.perf_counter() - t0
    print(f"labels: TextGrid write+read {len(utt.phones) / t_tg:.0f} phones/s, "
          f"HTS write+read {len(utt.phones) / t_hts:.0f} phones/s")


if __name__ == "__main__":
    main()
