"""How `generate` draws, as one typed config: the run's own settings (decoding, best of N,
seed, batches, workers) and the decoder's (`DecoderConfig`), as transformers' `GenerationConfig`
carries a generation's. Keyword settings given to `generate` are sorted into it once, by name,
at the entry (`GenerateConfig.of`); everything below receives the config, never loose keywords."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from ..core import tokens as tk

# the decoder (and torch) load on first use: the command line reads its options without them
if TYPE_CHECKING:
    from ..decoding import DecoderConfig

DECODINGS = ("greedy", "sample", "constrained", "constrained-sample")


class Stopped(Exception):
    """A run its `keep_going` stopped; nothing of it is returned."""


def decoder_config(decoding: str, samples: int = 1, **settings) -> DecoderConfig:
    """The configuration a decoding draws with: best of N's preset, every other constrained
    decoding's, with `settings` over it."""
    from ..decoding import BEST_OF, CONSTRAINED, DecoderConfig
    preset = BEST_OF if samples > 1 else CONSTRAINED if decoding.startswith("constrained") else DecoderConfig()
    return preset.replace(**settings)


def decoder_settings(decoding: str, samples: int = 1) -> dict:
    """The settings a decoding draws with unless told otherwise (its preset's)."""
    return decoder_config(decoding, samples).settings()


@dataclass(frozen=True)
class GenerateConfig:
    """One `generate` run's settings. `decoder`: the decoder's whole configuration, or None for
    the decoding's preset (`decoder_config`: best of N's with `samples` > 1, the constrained
    preset for constrained decodings, the defaults for greedy and sampling).

    >>> GenerateConfig.of(decoding="constrained", samples=8, temperature=1.0).decoder.temperature
    1.0
    >>> from ergoshort.decoding import CONSTRAINED
    >>> GenerateConfig.of(decoding="constrained").resolved() == CONSTRAINED
    True
    >>> GenerateConfig.of(temprature=0.5)
    Traceback (most recent call last):
    ...
    ValueError: unknown setting 'temprature'; settings: access, backtrack, batch_size, decoding, front_door, gap, keep_always, keep_going, keep_rooms, largest, last_region, last_try, max_len, max_retries, max_vertices, plausible, plausible_fallback, plausible_programme, programme, programme_draws, progress, required_first, reserve, samples, seed, select, sizes, temperature, tile, top_p, workers
    """
    decoding: str = "greedy"
    samples: int = 1                        # best of N: N constrained draws a prompt, one kept
    select: str = "coverage-then-ergonomic"
    seed: int = 0
    batch_size: int = 64                    # prompts a batch (best of N: rows, that is prompts x samples)
    workers: int = 1                        # processes of one thread each that decode the batches in turn
    progress: bool = True
    keep_rooms: bool = False                # lock and complete: each prompt's rooms kept exactly
    programme_draws: int = 8                # redraws of a plan that ended short of its programme
    max_len: int = tk.CONTEXT_LENGTH
    decoder: DecoderConfig | None = None
    # called with the draws finished so far, between draws of constrained decodings; False stops
    # the run (`Stopped`): a person waiting sees the progress and can give up (the studio)
    keep_going: Callable[[int], bool] | None = None

    @classmethod
    def of(cls, config: GenerateConfig | DecoderConfig | None = None, **settings) -> GenerateConfig:
        """`config` with `settings` over it. A setting named like a field of this class sets it;
        any other must be a `DecoderConfig` field (temperature, programme, reserve, ...) and is
        laid over the decoding's preset, as is a `DecoderConfig` given as `config`."""
        from ..decoding import DecoderConfig
        if config is not None and not isinstance(config, (GenerateConfig, DecoderConfig)):
            raise TypeError(f"config must be a GenerateConfig or a DecoderConfig, got {type(config).__name__}")
        own = {f.name for f in dataclasses.fields(cls)} - {"decoder"}
        run = {k: settings.pop(k) for k in list(settings) if k in own}
        decoder_fields = {f.name for f in dataclasses.fields(DecoderConfig)}
        unknown = [k for k in settings if k not in decoder_fields]
        if unknown:
            known = ", ".join(sorted((decoder_fields | own) - {"avoid_slivers"}))
            raise ValueError(f"unknown setting {unknown[0]!r}; settings: {known}")
        base = config if isinstance(config, GenerateConfig) else cls()
        out = dataclasses.replace(base, **run)
        if isinstance(config, DecoderConfig):       # a base of the decoder's: the preset goes over it
            return dataclasses.replace(out, decoder=config.replace(
                **{**decoder_settings(out.decoding, out.samples), **settings}))
        if settings:
            return dataclasses.replace(out, decoder=out.resolved().replace(**settings))
        return out

    def resolved(self) -> DecoderConfig:
        """The decoder's configuration this run draws with."""
        return self.decoder if self.decoder is not None else decoder_config(self.decoding, self.samples)
