"""People faults (``GROUPS['people']``): mishear, silence, paraphrase."""

from __future__ import annotations

import numpy as np

MAX_WORDS = 64  # mishear garbles at most this many words of a reply
NOISE_WORDS = ("uh", "um", "er", "hmm", "mm", "the", "a", "so", "and", "then", "well", "it")


class PeopleFaults:
    """The people faults, applied to each reply a person gives.

    A part of ``FaultInjector`` (``sim/faults/injector.py``): the per-fault state (``self.s``, the
    episodes, queues and the rest, set up in its ``__init__``), ``inject``, ``_i`` and the free
    places are there.
    """

    def reply(self, t: float, who: str, text: str, meaning) -> str | None:
        """A person's reply (``meaning``: what it answers, or None): the text heard, or None."""
        return self.reply_said(t, who, text, meaning)[0]

    def reply_said(self, t: float, who: str, text: str, meaning) -> tuple[str | None, str, tuple | None]:
        """A person's reply, as ``reply`` (the same draws), and what was said: ``(heard, said,
        said_meaning)``. A paraphrase changes the words said (a hedge also drops the meaning:
        nothing was answered); a mishear changes only what is heard; silence: nothing is heard
        (``heard`` None) as nothing was said."""
        said, said_meaning = text, meaning
        if "paraphrase" in self.s:
            from sim import paraphrases

            rng = self.s["paraphrase"].rng
            u, pick = float(rng.random()), float(rng.random())
            if meaning and u < self._i("paraphrase", t):
                new = paraphrases.paraphrase(meaning, pick, float(rng.random()))
                self.inject(t, "paraphrase", f"{who}: {text!r} said as {new!r}")
                text = said = new
                if new in paraphrases.UNSURE:
                    said_meaning = None
        if "mishear" in self.s:
            rng = self.s["mishear"].rng
            # a fixed number of draws per reply, whatever its length (another fault may have changed it)
            u, forced_u = float(rng.random()), float(rng.random())
            r1, r2 = rng.random(MAX_WORDS), rng.random(MAX_WORDS)
            noise = rng.integers(len(NOISE_WORDS), size=MAX_WORDS)
            words = text.split()
            if u < self._i("mishear", t) and words:
                out = []
                n = min(len(words), MAX_WORDS)
                changed = np.zeros(len(words), dtype=bool)
                changed[:n] = r1[:n] < 0.4
                if not changed.any():
                    changed[int(forced_u * n)] = True
                for j, w in enumerate(words):
                    if not changed[j]:
                        out.append(w)
                    elif r2[j] >= 0.5:  # else dropped
                        out.append(NOISE_WORDS[noise[j]])
                new = " ".join(out) or NOISE_WORDS[noise[0]]
                self.inject(t, "mishear", f"{who}: {text!r} heard as {new!r}")
                text = new
        if "silence" in self.s:
            u = float(self.s["silence"].rng.random())
            if u < self._i("silence", t):
                self.inject(t, "silence", f"{who}: no answer (would have said {text!r})")
                return None, said, said_meaning
        return text, said, said_meaning
