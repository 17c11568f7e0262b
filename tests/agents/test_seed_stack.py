"""Seed stacking (agents/seed_stack.py): N stacked seeds update like N single agents."""

from __future__ import annotations

import copy

import pytest
import torch

from bipedbench.agents import get_agent
from bipedbench.agents.common import Batch
from bipedbench.agents.seed_stack import SeedStack, SeedStackError

OBS, ACT, B = 22, 6, 16
AGENTS = ["td3", "atd3", "atd3_rnn"]
#: ‖θ_stacked − θ_alone‖ / ‖θ_alone − θ_initial‖ after the updates below. In float64 the two
#: agree to rounding (measured ≤ 5e-15: the same arithmetic). In float32 they round
#: differently (bmm vs mm, this Adam vs torch's fused one) and Adam amplifies that where a
#: gradient element is near its eps (1e-8): measured 1e-5 to 9e-3 here.
RELATIVE = {torch.float64: 1e-12, torch.float32: 3e-2}


@pytest.fixture(params=[torch.float64, torch.float32], ids=["float64", "float32"])
def dtype(request):
    previous = torch.get_default_dtype()
    torch.set_default_dtype(request.param)
    yield request.param
    torch.set_default_dtype(previous)


def build(name: str, seed: int, **config):
    cls = get_agent(name)
    torch.manual_seed(seed)
    agent = cls(OBS, ACT, cls.config_class(**config), torch.device("cpu"))
    return agent, torch.get_rng_state()


def batch(g: torch.Generator, window: int) -> Batch:
    return Batch(
        obs=torch.randn(B, window, OBS, generator=g),
        action=torch.rand(B, ACT, generator=g) * 2 - 1,
        reward=torch.randn(B, generator=g),
        next_obs=torch.randn(B, window, OBS, generator=g),
        not_done=(torch.rand(B, generator=g) > 0.1).float(),
    )


def stacked_batch(batches: list[Batch | None], noise: list[torch.Tensor | None]) -> Batch:
    ref = next(b for b in batches if b is not None)
    fields = {}
    for key in ("obs", "action", "reward", "next_obs", "not_done"):
        like = getattr(ref, key)
        fields[key] = torch.stack(
            [getattr(b, key) if b is not None else torch.zeros_like(like) for b in batches]
        )
    act = ref.action
    fields["smoothing_noise"] = torch.stack(
        [n if n is not None else torch.zeros_like(act) for n in noise]
    )
    return Batch(**fields)


def params_of(agent) -> dict[str, torch.Tensor]:
    state = agent.state_dict()
    return {
        f"{m}.{k}": v
        for m in ("actor", "q1", "q2", "actor_target", "q1_target", "q2_target")
        for k, v in state[m].items()
    }


@pytest.mark.parametrize("name", AGENTS)
def test_stacked_updates_match_single_agents_with_uneven_counts(name: str, dtype) -> None:
    """Three seeds with 5, 8 and 3 updates in a round, then 4 each: each seed's parameters,
    Adam state and update counter match the same seed trained alone."""
    seeds = [0, 1, 2]
    rounds = [[5, 8, 3], [4, 4, 4]]
    window = get_agent(name).config_class().window if name == "atd3_rnn" else 1
    data = {s: torch.Generator().manual_seed(100 + s) for s in seeds}
    batches = {
        s: [batch(data[s], window) for _ in range(sum(r[i] for r in rounds))]
        for i, s in enumerate(seeds)
    }

    # Alone: the single-seed path (torch's global generator draws the smoothing noise).
    singles = {}
    for s in seeds:
        agent, rng = build(name, s)
        torch.set_rng_state(rng)
        for b in batches[s]:
            agent.update(b)
        singles[s] = agent

    built = [build(name, s) for s in seeds]
    gens = [torch.Generator() for _ in seeds]
    for g, (_, rng) in zip(gens, built, strict=True):
        g.set_state(rng)
    stack = SeedStack([a for a, _ in built])
    # Seeds join as the batched trainer lets them: each waits until its own update count
    # and the stack's agree modulo the policy delay, then takes its updates one per step.
    used = [0, 0, 0]
    for counts in rounds:
        left = list(counts)
        wait = [stack.wait(k) for k in range(3)]
        while any(left):
            on = [left[k] > 0 and wait[k] == 0 for k in range(3)]
            wait = [max(w - 1, 0) for w in wait]
            if not any(on):
                stack.skip()
                continue
            bs, noise = [], []
            for k, s in enumerate(seeds):
                if on[k]:
                    bs.append(batches[s][used[k]])
                    used[k] += 1
                    noise.append(torch.randn(B, ACT, generator=gens[k]))
                    left[k] -= 1
                else:
                    bs.append(None)
                    noise.append(None)
            stack.step(on, stacked_batch(bs, noise))

    for k, s in enumerate(seeds):
        state = stack.seed_state_dict(k)
        expected = singles[s].state_dict()
        assert state["updates"] == expected["updates"] == sum(r[k] for r in rounds)
        restored, _ = build(name, 99)
        restored.load_state_dict(state)  # a single-seed agent loads a stacked seed's state
        got, want = params_of(restored), params_of(singles[s])
        initial = params_of(build(name, s)[0])
        keys = list(want)

        def flat(d: dict[str, torch.Tensor], keys: list[str] = keys) -> torch.Tensor:
            return torch.cat([d[key].flatten() for key in keys])

        moved = (flat(want) - flat(initial)).norm().item()
        relative = (flat(got) - flat(want)).norm().item() / moved
        assert moved > 1e-2  # the updates did change the parameters
        assert relative < RELATIVE[dtype], f"seed {s}: relative difference {relative:.2e}"
        for opt in ("actor_opt", "critic_opt"):
            a, b = state[opt]["state"], expected[opt]["state"]
            assert a.keys() == b.keys()
            for i in a:
                assert float(a[i]["step"]) == float(b[i]["step"])
                if dtype == torch.float64:
                    torch.testing.assert_close(a[i]["exp_avg"], b[i]["exp_avg"])
                    torch.testing.assert_close(a[i]["exp_avg_sq"], b[i]["exp_avg_sq"])


def test_seed_views_act_with_the_stacked_weights() -> None:
    """A seed's own agent acts with the stacked weights as they are updated."""
    built = [build("td3", s) for s in (0, 1)]
    stack = SeedStack([a for a, _ in built])
    obs = torch.randn(1, OBS).numpy()
    before = built[1][0].act(obs)
    g = torch.Generator().manual_seed(0)
    b = [batch(g, 1), batch(g, 1)]
    for _ in range(2):
        stack.step([True, True], stacked_batch(b, [torch.zeros(B, ACT)] * 2))
    after = built[1][0].act(obs)
    assert not (before == after).all()
    single = copy.deepcopy(built[1][0])
    single.load_state_dict(stack.seed_state_dict(1))
    assert (single.act(obs) == after).all()


def test_masked_seed_does_not_move() -> None:
    built = [build("atd3_rnn", s) for s in (0, 1)]
    stack = SeedStack([a for a, _ in built])
    frozen = copy.deepcopy(stack.seed_state_dict(1))
    g = torch.Generator().manual_seed(0)
    for _ in range(4):
        stack.step(
            [True, False], stacked_batch([batch(g, 2), batch(g, 2)], [torch.randn(B, ACT)] * 2)
        )
    now = stack.seed_state_dict(1)
    for key, value in params_of_state(frozen).items():
        assert torch.equal(value, params_of_state(now)[key]), key
    assert now["critic_opt"]["state"] == {} == frozen["critic_opt"]["state"]


def params_of_state(state) -> dict[str, torch.Tensor]:
    return {
        f"{m}.{k}": v
        for m in ("actor", "q1", "q2", "actor_target", "q1_target", "q2_target")
        for k, v in state[m].items()
    }


def test_agents_without_opt_in_are_refused() -> None:
    class Plain:
        seed_batching = False

    with pytest.raises(SeedStackError, match="seed_batching"):
        SeedStack([Plain(), Plain()])
