"""Lip-sync, the product: recordings (or a live stream) to the mouth cues, blendshapes and landmarks that
animation tools read, with the models vsynth ships. Built on :mod:`common.lipsync`.

- :mod:`~reports.lipsync.system`: a trained system as lip-sync runs it, with its calibration;
- :mod:`~reports.lipsync.defaults`: which model each use runs (the shipped models in ``models/``);
- :mod:`~reports.lipsync.options`: the options of an output, checked once for every command;
- :mod:`~reports.lipsync.timing`: how speech is timed (alignment, recognition, the sound's pauses, espeak);
- :mod:`~reports.lipsync.outputs`: the text of one output file;
- :mod:`~reports.lipsync.batch`: ``vsynth lipsync``, many files at once;
- :mod:`~reports.lipsync.live`: live lip-sync of a stream; its sources (:mod:`~reports.lipsync.sources`) and
  outputs (:mod:`~reports.lipsync.server`, the page and WebSocket; :mod:`~reports.lipsync.vmc`, VTuber apps);
- :mod:`~reports.lipsync.calibration`: the motion scale and lip-shape classifier learnt after training;
- :mod:`~reports.lipsync.build`: ``make lipsync-model``, the shipped models rebuilt from GRID s1.

``rhubarb`` (Rhubarb Lip Sync's command line) is :mod:`reports.cli.rhubarb`.
"""
