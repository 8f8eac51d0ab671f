"""PyTorch CPU twin of ficl-agent's DEFAULT network, timed as `ficl bench agent` times it.

The network mirrors crates/agent/src/network.rs with NetworkConfig::default()
(crates/agent/src/config.rs), op for op:

  image u8 HWC -> float NCHW / 255
  stem    Conv2d(3 -> 16, 4x4, stride 4, no padding) + ReLU            (64x64 -> 16x16)
  stage   Conv2d(16 -> 32, 3x3, stride 2, padding 1), no activation    (16x16 -> 8x8)
  block   x + c2(relu(c1(relu(x)))), both 3x3/1/1 at 32 channels
  ReLU, flatten (32*8*8 = 2048), Linear(2048 -> 128) + ReLU            (encoder features)
  x = cat([features, normalised 8-value vector])                       (136)
  actor   Linear(136,128)+tanh, Linear(128,128)+tanh -> pi Linear(128, 5)   (Gaussian mean)
  critic  Linear(136,128)+tanh, Linear(128,128)+tanh -> v  Linear(128, 1)
  log_std: a state-independent parameter of 5 values
  = 355 067 parameters (checked below against the Rust count).

Initialisation is CleanRL's (orthogonal, gain sqrt 2 hidden, 0.01 policy head, 1 value head,
zero biases); it does not affect timings but keeps the twin faithful.

Timings (median ms, as crates/agent/src/bench.rs::time_network measures burn):
  infer_bN   one `act` call on N observations: normalise the raw vector with running
             statistics (clip 10), u8 HWC image -> float NCHW / 255, forward under no_grad,
             Gaussian sample with the state-independent std, log-prob, clipped actions, results
             to numpy.
  train_b64  one PPO update over a 512-sample rollout (16 envs x 32 steps), 1 epoch of
             8 shuffled minibatches of 64, divided by 8 -- each minibatch: gather from the u8
             image buffer, advantage normalisation, forward, CleanRL's clipped surrogate +
             clipped value loss + entropy, backward, clip_grad_norm_(0.5), Adam(3e-4, eps 1e-5);
             the update also computes bootstrap values for the 16 cut observations and GAE,
             as the Rust update does.
  learner    end-to-end throughput with the default [ppo] table (4 epochs x minibatch 64):
             16 envs x 64 steps of batched `act` on random observations (no renderer), then
             one update; mean of 3 iterations after a warm-up (like `ficl bench agent`).

Output: one `torch key=value` line per figure (parsed by benches/side_by_side.sh).

Usage: python3 benches/torch_default_net.py [--size 64] [--threads 2] [--reps 12] [--no-learner]
"""
import argparse
import math
import statistics
import time

import numpy as np
import torch
import torch.nn as nn

OBS_LEN = 8  # ficl_drone::OBS_LEN
ACTION_LEN = 5  # ficl_drone::ACTION_LEN
RUST_DEFAULT_PARAMS = 355_067  # `ficl bench agent`, default network, 64x64
HALF_LN_2PI = 0.5 * math.log(2 * math.pi)


def ortho(layer, gain):
    nn.init.orthogonal_(layer.weight, gain)
    nn.init.zeros_(layer.bias)
    return layer


class ResBlock(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c1 = ortho(nn.Conv2d(c, c, 3, 1, 1), math.sqrt(2))
        self.c2 = ortho(nn.Conv2d(c, c, 3, 1, 1), math.sqrt(2))

    def forward(self, x):
        return x + self.c2(torch.relu(self.c1(torch.relu(x))))


def trunk(d_in, sizes):
    layers = []
    for h in sizes:
        layers += [ortho(nn.Linear(d_in, h), math.sqrt(2)), nn.Tanh()]
        d_in = h
    return nn.Sequential(*layers)


class ActorCritic(nn.Module):
    def __init__(self, size=64, vec=OBS_LEN, actions=ACTION_LEN):
        super().__init__()
        self.stem = ortho(nn.Conv2d(3, 16, 4, 4, 0), math.sqrt(2))
        self.down = ortho(nn.Conv2d(16, 32, 3, 2, 1), math.sqrt(2))
        self.block = ResBlock(32)
        s = (size - 4) // 4 + 1
        s = (s + 2 - 3) // 2 + 1
        self.fc = ortho(nn.Linear(32 * s * s, 128), math.sqrt(2))
        self.actor = trunk(128 + vec, [128, 128])
        self.critic = trunk(128 + vec, [128, 128])
        self.pi = ortho(nn.Linear(128, actions), 0.01)
        self.v = ortho(nn.Linear(128, 1), 1.0)
        self.log_std = nn.Parameter(torch.zeros(actions))

    def forward(self, img, vec):
        x = torch.relu(self.stem(img))
        x = self.block(self.down(x))
        f = torch.relu(self.fc(torch.relu(x).flatten(1)))
        x = torch.cat([f, vec], 1)
        return self.pi(self.actor(x)), self.v(self.critic(x))


def to_image_tensor(u8_hwc):
    """[n, h, w, 3] uint8 -> [n, 3, h, w] float32 in [0, 1] (contiguous, as burn builds it)."""
    return torch.from_numpy(u8_hwc).permute(0, 3, 1, 2).float().div_(255.0).contiguous()


class Agent:
    def __init__(self, size, update_epochs, minibatch=64):
        self.net = ActorCritic(size)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=3e-4, eps=1e-5)
        self.obs_mean = np.zeros(OBS_LEN)
        self.obs_var = np.ones(OBS_LEN)
        self.epochs, self.minibatch = update_epochs, minibatch

    def normalized(self, v):
        return np.clip((v - self.obs_mean) / np.sqrt(self.obs_var + 1e-8), -10, 10).astype(np.float32)

    def act(self, vec, img):
        with torch.no_grad():
            mean, value = self.net(to_image_tensor(img), torch.from_numpy(self.normalized(vec)))
            ls = self.net.log_std
            u = mean + ls.exp() * torch.randn_like(mean)
            z = (u - mean) * (-ls).exp()
            logp = (-0.5 * z * z - ls).sum(1) - mean.shape[1] * HALF_LN_2PI
            actions = u.clamp(-1.0, 1.0)  # action_bound = "clip"; PPO keeps the raw sample
        return u.numpy(), logp.numpy(), value.squeeze(1).numpy(), actions.numpy()

    def values(self, vec, img):
        with torch.no_grad():
            return self.net(to_image_tensor(img), torch.from_numpy(self.normalized(vec)))[1].squeeze(1).numpy()

    def update(self, r, boot_vec, boot_img, gamma=0.99, lam=0.95, clip=0.2):
        """PPO update on rollout `r` (arrays shaped [steps, envs, ...]); returns minibatch steps."""
        steps, envs = r["rew"].shape
        boot = self.values(boot_vec, boot_img)
        adv = np.zeros((steps, envs), np.float32)
        last = np.zeros(envs, np.float32)
        for t in reversed(range(steps)):
            nv = boot if t == steps - 1 else r["val"][t + 1]
            nonterm = 1.0 - r["done"][t]
            delta = r["rew"][t] + gamma * nv * nonterm - r["val"][t]
            last = delta + gamma * lam * nonterm * last
            adv[t] = last
        ret = adv + r["val"]
        n = steps * envs
        b_vec = self.normalized(r["vec"].reshape(n, OBS_LEN))
        b_img = r["img"].reshape(n, *r["img"].shape[2:])
        b_u, b_lp = r["u"].reshape(n, -1), r["lp"].reshape(n)
        b_val, b_adv, b_ret = r["val"].reshape(n), adv.reshape(n), ret.reshape(n)
        mb_steps = 0
        for _ in range(self.epochs):
            idx = np.random.permutation(n)
            for s in range(0, n, self.minibatch):
                i = idx[s:s + self.minibatch]
                a = b_adv[i]
                a = (a - a.mean()) / (a.std(ddof=1) + 1e-8)
                mean, value = self.net(to_image_tensor(b_img[i]), torch.from_numpy(b_vec[i]))
                ls = self.net.log_std
                z = (torch.from_numpy(b_u[i]) - mean) * (-ls).exp()
                logp = (-0.5 * z * z - ls).sum(1) - mean.shape[1] * HALF_LN_2PI
                ratio = (logp - torch.from_numpy(b_lp[i])).exp()
                na = -torch.from_numpy(a)
                pg = torch.max(na * ratio, na * ratio.clamp(1 - clip, 1 + clip)).mean()
                v = value.squeeze(1)
                old_v, rt = torch.from_numpy(b_val[i]), torch.from_numpy(b_ret[i])
                v_clip = old_v + (v - old_v).clamp(-clip, clip)
                v_loss = 0.5 * torch.max((v - rt) ** 2, (v_clip - rt) ** 2).mean()
                entropy = (ls + 0.5 + HALF_LN_2PI).sum()
                loss = pg - 0.0 * entropy + 0.5 * v_loss
                self.opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(self.net.parameters(), 0.5)
                self.opt.step()
                mb_steps += 1
        return mb_steps


def random_obs(rng, n, size):
    return (rng.uniform(-1, 1, (n, OBS_LEN)).astype(np.float32),
            rng.integers(0, 256, (n, size, size, 3), dtype=np.uint8))


def collect(agent, rng, envs, steps, size):
    r = {k: [] for k in ("vec", "img", "u", "lp", "val", "rew", "done")}
    for _ in range(steps):
        vec, img = random_obs(rng, envs, size)
        u, lp, val, _ = agent.act(vec, img)
        for k, x in (("vec", vec), ("img", img), ("u", u), ("lp", lp), ("val", val)):
            r[k].append(x)
        r["rew"].append(rng.uniform(-1, 1, envs).astype(np.float32))
        r["done"].append((rng.uniform(0, 1, envs) < 0.01).astype(np.float32))
    r = {k: np.stack(v) for k, v in r.items()}
    return r, *random_obs(rng, envs, size)


def mflop_per_frame(net, size):
    """Convolution and linear FLOPs (2 per MAC) of one frame, counted as network.rs counts them."""
    macs = [0]

    def hook(m, _inp, out):
        if isinstance(m, nn.Conv2d):
            macs[0] += out.numel() * m.in_channels * m.kernel_size[0] * m.kernel_size[1]
        else:
            macs[0] += m.in_features * m.out_features
    hs = [m.register_forward_hook(hook) for m in net.modules() if isinstance(m, (nn.Conv2d, nn.Linear))]
    with torch.no_grad():
        net(torch.zeros(1, 3, size, size), torch.zeros(1, OBS_LEN))
    for h in hs:
        h.remove()
    return 2 * macs[0] / 1e6


def med_ms(f, warm, reps):
    for _ in range(warm):
        f()
    ts = []
    for _ in range(max(reps, 1)):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts) * 1e3


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=64)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--reps", type=int, default=12, help="as `ficl bench agent --reps`")
    p.add_argument("--batches", default="1,8,16", help="inference batch sizes")
    p.add_argument("--no-learner", action="store_true", help="skip the end-to-end learner run")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)

    agent = Agent(args.size, update_epochs=1)
    params = sum(p.numel() for p in agent.net.parameters())
    print(f"torch version={torch.__version__} threads={torch.get_num_threads()} size={args.size}")
    print(f"torch params={params} mflop_per_frame={mflop_per_frame(agent.net, args.size):.2f}")
    if args.size == 64 and params != RUST_DEFAULT_PARAMS:
        raise SystemExit(f"parameter count {params} != Rust default network's {RUST_DEFAULT_PARAMS}")
    for b in (int(x) for x in args.batches.split(",")):
        vec, img = random_obs(rng, b, args.size)
        # Same repetitions as bench.rs: 4x reps at batch 1, reps otherwise.
        ms = med_ms(lambda: agent.act(vec, img), 3, args.reps * 4 if b == 1 else args.reps)
        print(f"torch infer_b{b}_ms={ms:.3f}")
    r, bv, bi = collect(agent, rng, 16, 32, args.size)  # 512 samples = 8 minibatches of 64
    mbs = [1]

    def upd():
        mbs[0] = agent.update(r, bv, bi)
    ms = med_ms(upd, 1, max(-(-args.reps // 4), 2))
    print(f"torch train_b64_ms={ms / mbs[0]:.3f}")

    if not args.no_learner:
        agent = Agent(args.size, update_epochs=4)
        envs, steps, iters = 16, 64, 3
        roll = upd_s = 0.0
        for it in range(iters + 1):
            t = time.perf_counter()
            r, bv, bi = collect(agent, rng, envs, steps, args.size)
            t_roll = time.perf_counter() - t
            t = time.perf_counter()
            agent.update(r, bv, bi)
            t_upd = time.perf_counter() - t
            if it > 0:
                roll, upd_s = roll + t_roll, upd_s + t_upd
        roll, upd_s = roll / iters, upd_s / iters
        print(f"torch learner_rollout_s={roll:.3f} learner_update_s={upd_s:.3f}")
        print(f"torch learner_samples_per_s={envs * steps / (roll + upd_s):.0f}")


if __name__ == "__main__":
    main()
