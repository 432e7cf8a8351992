"""The mappers' presets (``paper``, ``fast``; see :mod:`dnn.estimators`) and the parameters both mappers take,
declared once with their documentation."""

PRESETS = {
    "dnn": {
        "paper": dict(hidden=3000, n_layers=3, dropout=0.5, optimizer="sgd", learning_rate=0.3, momentum=0.9,
                      batch_size=128, max_epochs=150, patience=10, init="keras", precision="auto", subsample=1),
        "fast": dict(hidden=375, n_layers=2, dropout=0.2, optimizer="adam", learning_rate=1e-3, momentum=0.9,
                     batch_size=256, max_epochs=40, patience=4, init="torch", precision="fp32", subsample=2),
    },
    "many_to_one": {
        "paper": dict(hidden=256, n_layers=3, dropout=0.5, optimizer="sgd", learning_rate=3e-5, momentum=0.9,
                      batch_size=128, max_epochs=150, patience=10, init="keras", precision="auto", subsample=1),
        "fast": dict(hidden=32, n_layers=2, dropout=0.1, optimizer="adam", learning_rate=2e-3, momentum=0.9,
                     batch_size=256, max_epochs=40, patience=4, init="torch", precision="fp32", subsample=2),
    },
    "encoder_decoder": {
        "paper": dict(hidden=256, n_layers=3, context=768, dropout=0.5, optimizer="sgd", learning_rate=3e-5,
                      momentum=0.9, batch_size=128, max_epochs=150, patience=10, init="keras", precision="auto",
                      subsample=1),
        "fast": dict(hidden=32, n_layers=2, context=96, dropout=0.1, optimizer="adam", learning_rate=2e-3,
                     momentum=0.9, batch_size=256, max_epochs=40, patience=4, init="torch", precision="fp32",
                     subsample=2),
    },
}


#: the parameters both mappers take, with their defaults, in signature order (documented in
#: :data:`_MAPPER_DOC`)
MAPPER_PARAMS = dict(preset="fast", n_output_frames=3, hidden=None, n_layers=None, dropout=None, optimizer=None,
                     learning_rate=None, momentum=None, batch_size=None, max_epochs=None, patience=None,
                     validation_fraction=0.1, device="auto", precision="auto", checkpoint_dir=None,
                     checkpoint_every=5, keep_checkpoints=False, random_state=0, subsample=None, resume=False)

_MAPPER_DOC = """preset : {"fast", "paper"}
    n_output_frames : int
        L (odd).
    hidden, n_layers, dropout, optimizer, learning_rate, momentum, batch_size, max_epochs, patience, subsample :
        Override the preset where not None (``subsample`` k: each epoch trains on every k-th example).
    validation_fraction : float
        Share of the training utterances held out for early stopping when ``fit`` is given no ``validation``.
    device : {"auto", "cpu", "cuda", "cuda:N", "mps"}
        Where to train and predict; ``auto`` picks CUDA, then MPS, then the CPU. An explicit device that is
        not available is an error.
    precision : {"auto", "fp32", "bf16", "fp16"}
        Autocast dtype: ``auto`` is the preset's (``fast``: fp32; ``paper``: the device's, bf16 where it
        computes it natively (CPUs with AVX512-BF16 or AMX), fp16 with gradient scaling on GPUs without bf16,
        else fp32).
    checkpoint_dir : str or None
        Where training checkpoints go (a killed fit resumes from one); None: none are written.
    checkpoint_every : int
    keep_checkpoints : bool
        Keep the last checkpoint after a successful fit; by default it is removed.
    random_state : int
        Seeds the held-out split, the data order and the initialisation.
    resume : bool
        Go on from a checkpoint of this very fit (same parameters and data) if ``checkpoint_dir`` holds one;
        by default every fit starts afresh."""
