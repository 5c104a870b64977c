"""The joint loss L = L_inv + fwd_weight * L_fwd, as one pure function."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import ml_collections
import optax


def normalize_poke(poke: jax.Array, config: ml_collections.ConfigDict) -> jax.Array:
  """[B, 4] (x, y, theta, length) -> [B, 5]: x, y scaled to [-1, 1] by the arena,
  cos theta, sin theta, and the length scaled to [-1, 1] over its range."""
  half = config.sim.arena_half
  lo, hi = config.sim.poke_length
  theta = poke[:, 2]
  length = (poke[:, 3] - (lo + hi) / 2) / ((hi - lo) / 2)
  return jnp.stack([poke[:, 0] / half, poke[:, 1] / half, jnp.cos(theta), jnp.sin(theta),
                    length], -1)


def joint_loss(params, model, batch: dict, config: ml_collections.ConfigDict,
               rng: jax.Array | None = None):
  """Sum of the three inverse cross-entropies plus fwd_weight times the forward L1.

  No-poke pairs (length bin `data.length_bins`) count in the length head only; location
  and angle losses and accuracies average over executed pokes.

  Args:
    params: model parameters.
    model: a `PokeModel`.
    batch: dataset features (`image_before`, `image_after`, `location_bin`, `angle_bin`,
      `length_bin`, `poke`), batched.
    config: the full config (model.fwd_weight, data bins, sim ranges).
    rng: the step's key, for dropout (`model.dropout`); None evaluates (no dropout).

  Returns:
    (loss, metrics) with per-head cross-entropies, top-1 accuracies and the forward L1.
  """
  executed = batch['length_bin'] != config.data.length_bins   # False for no-poke pairs.
  # A no-poke pair's location and angle are of a poke never executed: they carry no
  # signal, so those heads skip them, and the forward model sees u = 0 ("no poke"),
  # a code no real poke has (cos and sin of theta are never both 0).
  u = normalize_poke(batch['poke'], config) * executed[:, None]
  x_t, x_next, x_pred, (loc, ang, length) = model.apply(
      {'params': params}, batch['image_before'], batch['image_after'], batch['location_bin'],
      batch['angle_bin'], u, train=rng is not None,
      rngs={} if rng is None else {'dropout': rng})
  weight = executed.astype(jnp.float32)
  count = jnp.maximum(weight.sum(), 1.0)

  def ce(logits, labels, w=None):
    per = optax.softmax_cross_entropy_with_integer_labels(logits.astype(jnp.float32), labels)
    return per.mean() if w is None else jnp.sum(per * w) / count

  def acc(logits, labels, w=None):
    hit = (jnp.argmax(logits, -1) == labels).astype(jnp.float32)
    return hit.mean() if w is None else jnp.sum(hit * w) / count

  l_loc = ce(loc, batch['location_bin'], weight)
  l_ang = ce(ang, batch['angle_bin'], weight)
  l_len = ce(length, batch['length_bin'])
  inverse = l_loc + l_ang + l_len
  forward = jnp.mean(jnp.abs(x_pred.astype(jnp.float32) - x_next.astype(jnp.float32)))
  loss = inverse + config.model.fwd_weight * forward
  metrics = dict(loss=loss, inverse_loss=inverse, forward_l1=forward, location_ce=l_loc,
                 angle_ce=l_ang, length_ce=l_len,
                 location_acc=acc(loc, batch['location_bin'], weight),
                 angle_acc=acc(ang, batch['angle_bin'], weight),
                 length_acc=acc(length, batch['length_bin']))
  return loss, metrics
