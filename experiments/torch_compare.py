"""The `paper` model's training step in PyTorch, for the side-by-side speed comparison.

  python experiments/torch_compare.py [--batch 256] [--steps 30] [--no-compile]

The same network and loss as `poke_jax` with config `paper` (PokeModel, joint_loss):
AlexNet's five convolutions (96x11x11/4 VALID, 256x5x5, 384, 384, 256 x 3x3 SAME, ReLU,
3x3/2 max-pools after conv1, conv2, conv5) on both 227 x 227 images in one batched call;
the inverse model (two 1024-unit layers on [x_t, x_t+1], location 400, angle 36 given a
one-hot location, length 11 given one-hot location and angle, 512-unit head layers,
teacher forced); the forward model ([x_t, u_t] -> 1024 -> 1024 -> x_t+1); loss the three
cross-entropies plus 0.1 x L1; Adam after global-norm clipping at 1. Run as the issue
asks: bf16 autocast, channels_last, torch.compile. Prints samples/s on random batches,
the figure `python -m poke_jax.experiments.benchmark --only train
--config=poke_jax/configs/default.py:paper` prints for the JAX step.

PyTorch is not a dependency of poke_jax; the device machine's image has it
(`bash experiments/device_bench.sh torch` runs this script and then the JAX benchmark on
the same card).
"""

import argparse
import time

import torch
from torch import nn
import torch.nn.functional as F


class PaperModel(nn.Module):
  def __init__(self, locations=400, angles=36, lengths=11, hidden=1024):
    super().__init__()
    chans = (3, 96, 256, 384, 384, 256)
    kernels, strides = (11, 5, 3, 3, 3), (4, 1, 1, 1, 1)
    self.convs = nn.ModuleList(
        nn.Conv2d(chans[i], chans[i + 1], kernels[i], strides[i],
                  padding=0 if i == 0 else kernels[i] // 2) for i in range(5))
    feat = 6 * 6 * 256
    self.trunk = nn.Sequential(nn.Linear(2 * feat, hidden), nn.ReLU(),
                               nn.Linear(hidden, hidden), nn.ReLU())
    self.location = nn.Linear(hidden, locations)
    self.angle = nn.Sequential(nn.Linear(hidden + locations, hidden // 2), nn.ReLU(),
                               nn.Linear(hidden // 2, angles))
    self.length = nn.Sequential(nn.Linear(hidden + locations + angles, hidden // 2),
                                nn.ReLU(), nn.Linear(hidden // 2, lengths))
    self.forward_model = nn.Sequential(nn.Linear(feat + 5, hidden), nn.ReLU(),
                                       nn.Linear(hidden, hidden), nn.ReLU(),
                                       nn.Linear(hidden, feat))
    self.sizes = (locations, angles)

  def encode(self, images):
    x = images.float() / 255.0 - 0.5
    for i, conv in enumerate(self.convs):
      x = F.relu(conv(x))
      if i in (0, 1, 4):
        x = F.max_pool2d(x, 3, 2)
    # Flatten in (H, W, C) order, as the JAX model does.
    return x.permute(0, 2, 3, 1).flatten(1)

  def forward(self, before, after, loc, ang, length, u):
    x = self.encode(torch.cat([before, after], 0))
    x_t, x_next = x.chunk(2, 0)
    h = self.trunk(torch.cat([x_t, x_next], -1))
    loc_1h = F.one_hot(loc, self.sizes[0]).to(h.dtype)
    ang_1h = F.one_hot(ang, self.sizes[1]).to(h.dtype)
    inverse = (F.cross_entropy(self.location(h).float(), loc)
               + F.cross_entropy(self.angle(torch.cat([h, loc_1h], -1)).float(), ang)
               + F.cross_entropy(self.length(torch.cat([h, loc_1h, ang_1h], -1)).float(),
                                 length))
    predicted = self.forward_model(torch.cat([x_t, u.to(x_t.dtype)], -1))
    return inverse + 0.1 * (predicted.float() - x_next.float()).abs().mean()


def main():
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('--batch', type=int, default=256)
  parser.add_argument('--steps', type=int, default=30)
  parser.add_argument('--no-compile', action='store_true')
  args = parser.parse_args()
  device = 'cuda' if torch.cuda.is_available() else 'cpu'
  torch.backends.cudnn.benchmark = True
  torch.backends.cuda.matmul.allow_tf32 = True
  torch.backends.cudnn.allow_tf32 = True
  model = PaperModel().to(device).to(memory_format=torch.channels_last)
  optimizer = torch.optim.Adam(model.parameters(), lr=1e-4)
  b = args.batch
  g = torch.Generator(device='cpu').manual_seed(0)
  images = lambda: torch.randint(0, 256, (b, 3, 227, 227), generator=g, dtype=torch.uint8)
  batch = [images().to(device).contiguous(memory_format=torch.channels_last),
           images().to(device).contiguous(memory_format=torch.channels_last),
           torch.randint(0, 400, (b,), generator=g).to(device),
           torch.randint(0, 36, (b,), generator=g).to(device),
           torch.randint(0, 11, (b,), generator=g).to(device),
           torch.rand(b, 5, generator=g).to(device)]

  def step(*batch):
    with torch.autocast(device, dtype=torch.bfloat16):
      loss = model(*batch)
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
    optimizer.step()
    return loss

  run = step if args.no_compile else torch.compile(step)
  sync = torch.cuda.synchronize if device == 'cuda' else (lambda: None)
  start = time.perf_counter()
  for _ in range(3):
    loss = run(*batch)
  sync()
  print(f'device: {torch.cuda.get_device_name() if device == "cuda" else "cpu"}')
  print(f'first 3 steps incl. compile: {time.perf_counter() - start:.1f} s')
  start = time.perf_counter()
  for _ in range(args.steps):
    loss = run(*batch)
  sync()
  seconds = time.perf_counter() - start
  print(f'loss: {loss.item():.3f}')
  print(f'samples_per_s: {b * args.steps / seconds:.1f}')
  print(f'step_ms: {1e3 * seconds / args.steps:.1f}')


if __name__ == '__main__':
  main()
