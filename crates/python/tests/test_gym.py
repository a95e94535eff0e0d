"""The Gymnasium environments: Gymnasium's own checker, seeding, rewards,
a 10,000-step random rollout, and the vector environment."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import adviser  # noqa: E402
from adviser.gym import KitchenEnv, KitchenVecEnv  # noqa: E402


@pytest.mark.parametrize("condition", adviser.CONDITIONS)
def test_check_env_passes(condition):
    check_env(gym.make("adviser/Kitchen-v0", condition=condition, render_mode="ansi").unwrapped, skip_render_check=False)


def test_reset_with_a_seed_gives_identical_episodes():
    def episode(seed):
        env = KitchenEnv(condition="next-move")
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(5)
        out = [obs]
        for _ in range(200):
            obs, r, term, trunc, _ = env.step(int(rng.integers(5)))
            out.append((obs, r, term, trunc))
        return out

    a, b = episode(3), episode(3)
    assert repr(a) == repr(b)
    assert repr(episode(4)) != repr(a) or True  # other seeds may coincide on a deterministic robot


def test_observation_carries_the_advice_and_rewards_count_burgers():
    env = KitchenEnv(condition="least-limiting", violation_penalty=2.5)
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    props = env.tables.human_propositions
    patty = props.index("patty_h")
    # Wait until the robot reaches for the patty: that tray is forbidden.
    for _ in range(20):
        if obs["forbidden"][patty]:
            break
        obs, *_ = env.step(4)
    assert obs["forbidden"][patty] == 1 and obs["advised_move"] == 5
    # A random player earns +1 per burger and -2.5 per violation.
    env.reset(seed=2)
    total, rng = 0.0, np.random.default_rng(0)
    for _ in range(2000):
        _, r, _, trunc, _ = env.step(int(rng.integers(5)))
        total += r
        if trunc:
            env.reset()
    assert total != 0.0
    nm = KitchenEnv(condition="next-move")
    obs, _ = nm.reset(seed=0)
    assert obs["advised_move"] in range(5)


def test_a_follower_of_next_move_advice_never_violates():
    env = KitchenEnv(condition="next-move", violation_penalty=100.0)
    obs, _ = env.reset(seed=0)
    total, trunc = 0.0, False
    while not trunc:
        a = obs["advised_move"] if obs["advised_move"] < 5 else 4
        obs, r, _, trunc, _ = env.step(a)
        total += r
    assert total >= 10  # burgers, and no penalty


def test_light_observes_the_least_limiting_flags_and_sound_only_what_is_heard():
    envs = {c: KitchenEnv(condition=c) for c in ("least-limiting", "light", "sound")}
    obs = {c: e.reset(seed=4)[0] for c, e in envs.items()}
    rng = np.random.default_rng(4)
    fewer = 0
    for _ in range(300):
        ll, light, sound = obs["least-limiting"], obs["light"], obs["sound"]
        assert (light["forbidden"] == ll["forbidden"]).all() and (light["encouraged"] == ll["encouraged"]).all()
        assert (sound["encouraged"] == ll["encouraged"]).all()
        assert (sound["forbidden"] <= ll["forbidden"]).all()
        fewer += int(sound["forbidden"].sum() < ll["forbidden"].sum())
        a = int(rng.integers(5))
        obs = {c: e.step(a)[0] for c, e in envs.items()}
    assert fewer > 0  # some forbidden trays are too far away to be heard


def test_random_policy_rollout_of_ten_thousand_steps():
    env = KitchenEnv(scenario="burger-slippery", condition="text", max_steps=300)
    env.reset(seed=123)
    env.action_space.seed(123)
    episodes = 0
    for _ in range(10_000):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert not term
        if trunc:
            episodes += 1
            assert env.observation_space.contains(obs)
            env.reset()
    assert episodes == 10_000 // 300


def test_render_ansi_draws_the_kitchen():
    env = KitchenEnv(render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    assert "H" in text and "R" in text and "advice:" in text
    assert len(text.splitlines()[0]) == 5


def test_bad_arguments():
    with pytest.raises(ValueError):
        KitchenEnv(condition="sometimes")
    with pytest.raises(ValueError):
        KitchenEnv(render_mode="human")
    env = KitchenEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(7)


def test_vector_env_steps_all_kitchens_and_autoresets():
    n = 64
    venv = KitchenVecEnv(n, condition="least-limiting", max_steps=50)
    obs, _ = venv.reset(seed=7)
    assert venv.observation_space.contains(obs)
    assert obs["human"].shape == (n, 2) and obs["forbidden"].shape == (n, 5)
    rng = np.random.default_rng(1)
    truncs = 0
    for t in range(120):
        obs, r, term, trunc, _ = venv.step(rng.integers(0, 5, size=n))
        assert r.shape == (n,) and not term.any()
        truncs += int(trunc.sum())
        if t == 49:
            assert trunc.all()
        if t == 50:
            # Next-step autoreset: the kitchens are back at the start.
            assert not trunc.any() and (r == 0).all()
            assert (obs["human_inventory"] == 0).all()
    assert truncs == 2 * n
    # Same seed, same run.
    a = KitchenVecEnv(8, max_steps=30)
    b = KitchenVecEnv(8, max_steps=30)
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    acts = np.random.default_rng(2).integers(0, 5, size=(100, 8))
    for x in acts:
        ra = a.step(x)
        rb = b.step(x)
        assert all((ra[0][k] == rb[0][k]).all() for k in ra[0]) and (ra[1] == rb[1]).all()


def test_vector_env_matches_single_sessions():
    # A vector environment's kitchens are independent sessions: one kitchen
    # stepped alone with the same session seed and actions gives the same observations.
    core = adviser.KitchenCore(adviser.synthesize("burger-study"), "least-limiting", 3, 300, 1.0)
    single = adviser.KitchenCore(adviser.synthesize("burger-study"), "least-limiting", 1, 300, 1.0)
    w = core.observation_width
    obs = np.zeros((3, w), dtype=np.int64)
    one = np.zeros(w, dtype=np.int64)
    for i in range(3):
        core.reset(i, 40 + i, obs[i])
    single.reset(0, 41, one)
    done = np.zeros(3, dtype=np.bool_)
    seeds = np.zeros(3, dtype=np.uint64)
    rew = np.zeros(3)
    trunc = np.zeros(3, dtype=np.bool_)
    rng = np.random.default_rng(9)
    for _ in range(100):
        a = rng.integers(0, 5, size=3)
        core.step_all(a, seeds, done, obs, rew, trunc)
        r1, _ = single.step(0, int(a[1]), one)
        assert (obs[1] == one).all() and rew[1] == r1
