"""Re-run each shipped ``ddpg``/``eddpg`` seed's validation with the actor the harness
runs (exact fixed point, ``agents/exact.py``) beside the figures on its card.

Seeds trained before the exact-inference change were selected by float32
validation; this shows how far the two differ on the same 100 validation seeds
(``python tests/exact_validation.py``, ~1 min).
"""

from __future__ import annotations

from agents.controller import DDPGController, EDDPGController
from agents.evaluate import validate, validation_seeds


def main() -> None:
    seeds = validation_seeds(100)
    print("| agent | seed | card clean / attacked | exact actor clean / attacked |")
    print("|---|---|---|---|")
    for cls in (DDPGController, EDDPGController):
        for actor in cls().actors:
            hp, v = actor.card["hyperparameters"], actor.card["validation"]
            clean, attack = validate(actor, seeds, hp.get("env"), actor.frame_stack,
                                     bool(hp.get("obs_motion")))  # as training validated
            print(f"| {cls.agent} | {actor.card['seed']} | {v['clean']['success']:.2f} / "
                  f"{v['attack']['success']:.2f} | {clean.success:.2f} / {attack.success:.2f} |")


if __name__ == "__main__":
    main()
