"""Utterance data model and label file formats (TextGrid, HTK, HTS full context and questions, GRID)."""

from .build import PAUSE_LABELS, utterance_from_times
from .grid import AlignedWord, GRID_LETTERS, parse_grid_align, read_grid_align
from .htk import format_htk, load_htk, parse_htk, write_htk
from .hts import context_fields, format_hts, full_context_labels, load_hts, parse_hts, parse_label, write_hts
from .io import atomic_write_text
from .model import Interval, Utterance, to_frames
from .hts_questions import Question, parse_questions, question_file, questions, read_questions
from .textgrid import format_textgrid, load_textgrid, parse_textgrid, read_textgrid, write_textgrid

__all__ = [
    "AlignedWord", "GRID_LETTERS", "Interval", "PAUSE_LABELS", "Question", "Utterance", "atomic_write_text",
    "context_fields", "format_htk", "format_hts", "format_textgrid", "full_context_labels", "load_htk",
    "load_hts", "load_textgrid", "parse_grid_align", "parse_htk", "parse_hts", "parse_label",
    "parse_questions", "parse_textgrid", "question_file", "questions", "read_grid_align", "read_questions",
    "read_textgrid", "to_frames", "utterance_from_times", "write_htk", "write_hts", "write_textgrid",
]
