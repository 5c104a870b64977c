"""Configs: `--config=poke_jax/configs/default.py:VARIANT`, fields overridable one by one.

Variants:
  default: CPU-friendly 64x64 world with the 16 training objects, 1 to 3 in a scene.
  tiny: a small pool and short pokes for tests.
  paper: the paper's setting: 227 x 227 images, AlexNet's five convolutions, 100K pokes,
    batch 256, bf16 compute.
  gpu: the default model trained at the paper's scale on one GPU: 100K pokes, batch 256,
    3,000 steps (about 10 passes over the training split), the best validation kept.
  sim2d: the paper's 2-D study: a red rectangle on a plane poked by forces at a point
    (`sim.world='plane'`), seen from above at 64 x 64, the default model; see
    `poke_jax/experiments/sim_study.py`.
  sim2d_cpu: the same study scaled to a 2-core CPU: 32 x 32 images, a narrower encoder,
    1,500 steps of batch 64.
"""

import ml_collections


def sim_config() -> ml_collections.ConfigDict:
  """The world: object pool, scene size, poke execution and rest detection."""
  return ml_collections.ConfigDict(dict(
      world='arena',                # 'arena' (the finger, sim/world.py) or 'plane' (the 2-D
                                    # study's forces at a point, sim/plane.py).
      assets_dir='',                # '' is the world's folder: assets/ or assets/plane/.
      objects='train',              # 'train', 'novel', 'all' or comma-separated names.
      pool_size=4,                  # Objects per compiled world (see scene.object_pools).
      num_objects=3,                # Most objects standing in the arena per scene.
      min_objects=1,
      max_geom_pairs=-1,            # MJX broad-phase cap per collision group (-1: off).
      arena_half=0.3,               # Inner half-width of the arena (m), as in arena.xml.
      spawn_margin=0.015,           # Clearance between spawned objects and walls (m).
      spawn_candidates=24,
      poke_height=0.0,              # Finger frame height while poking (tip 1 cm above table).
      hover_height=0.17,            # Height the finger descends from and lifts to.
      retract=(0.0, -0.72, 0.3),    # Finger parking spot, outside the camera's view.
      descend_steps=20,             # Physics steps (4 ms each) per poke phase.
      push_steps=100,
      lift_steps=20,
      settle_steps=150,             # Cap on steps waiting for objects to come to rest.
      min_settle_steps=5,           # Steps always taken, so that rest is measured, not assumed.
      rest_speed=0.01,              # m/s: below this (and the angular bound) at rest.
      rest_angular_speed=0.1,       # rad/s.
      poke_length=(0.04, 0.12),     # Range of poke lengths l (m).
      poke_reach=0.0,               # Plane world: a force at p acts on an object this close
                                    # (m), at its nearest point (the arena's finger has a size).
      steps_per_check=1,            # MJX: physics steps of a batch between its checks for a
                                    # busy world, each a wait on the device (results do not
                                    # depend on it; see PokeWorld._simulate).
      warp_contacts=32,             # MJX Warp buffers per world: contacts and constraint
      warp_constraints=192,         # rows (settled tiny worlds used < 7 and <= 48; Warp
                                    # warns when a step overflows them).
  ))


def render_config() -> ml_collections.ConfigDict:
  return ml_collections.ConfigDict(dict(
      camera='kinect',
      height=64,
      width=64,
      shadows=True,
      noise_std=0.0,                # Gaussian sensor noise, in 0..255 units.
      randomization=dict(           # Domain randomization hooks, off by default.
          light_angle=0.0, light_gain=0.0, color=0.0, camera_pos=0.0, camera_angle=0.0),
  ))


def data_config() -> ml_collections.ConfigDict:
  """Random-poke dataset synthesis (`python -m poke_jax.experiments.generate`)."""
  return ml_collections.ConfigDict(dict(
      backend='auto',               # 'mjx', 'mujoco' (C engine) or 'auto' (mujoco where the
                                    # world runs on it: faster end to end, GPUs included).
      mjx_impl='auto',              # MJX's 'jax' or 'warp' kernels; 'auto': warp on a CUDA GPU
                                    # where warp-lang is installed, else jax.
      num_pokes=15_000,             # Pairs over all splits (rounded up to whole episodes).
      pokes_per_episode=10,         # K pokes in a row per scene.
      validation_fraction=0.05,     # Of the episodes (scenes), held out.
      test_fraction=0.05,
      batch_size=256,               # Episodes simulated together.
      num_threads=0,                # C engine threads (0: all cores).
      # The shards' per-record compression: 'zstd:LEVEL' (TFDS's own is zstd:3, whose shards
      # are 9 to 24% smaller and 1.4x to 1.5x slower to write), 'snappy' or 'uncompressed'.
      # Not part of what the dataset is.
      compression='zstd:1',
      # Processes that encode, serialize and write the shards side by side (0: the writing
      # thread of the simulating process; -1: half the cores, at most 8, on machines of 8
      # cores or more, else 0). Not part of what the dataset is: the shards' bytes are the same.
      writers=-1,
      # Object pools simulated side by side, each in a thread: the same pairs, in the same
      # order. With the C engine on a 16-core host it shortens the simulation, not the wall
      # time, which the writing of the last shards bounds
      # (experiments/results/generate_pipeline_h100.md). Not with MJX's Warp kernels.
      concurrent_pools=1,
      # 'No poke' (the 11th length bin) labels pairs in which no object moved
      # no_poke_distance (m) or more: eval.success_distance, so that a planner that stops
      # on it stops once the goal is reached within the evaluation's tolerance (half of it
      # leaves greedy poking objects 2 cm from their goals, and a poke that close often
      # sends them far off: experiments/results/poker_cpu.md). A no_poke_fraction of steps
      # pokes nothing and shows the scene placed again, objects shifted by less than that
      # distance and turned by up to no_poke_turn (rad). 0 m: only steps that pokes
      # nothing, their two images identical.
      no_poke_fraction=0.1,
      no_poke_distance=0.03,
      no_poke_turn=0.5,
      moved_threshold=0.01,         # m: a poke "moved" something if an object moved this far.
      location_grid=20,             # Label bins, as in the paper.
      angle_bins=36,
      length_bins=10,
  ))


def model_config() -> ml_collections.ConfigDict:
  """The joint model; the encoder is AlexNet's five convolutions scaled to 64 x 64."""
  return ml_collections.ConfigDict(dict(
      # No pool after conv5 at 64 x 64: x_t keeps conv5's 6 x 6 map, whose positions the
      # inverse model compares across the two images (a 2 x 2 pool5 lost the angle).
      encoder=dict(features=(32, 64, 96, 96, 64), conv1_kernel=5, conv1_stride=2,
                   conv2_kernel=5, pools=(1, 2)),
      feature_dim=0,                # Projection of conv5 to x_t (0: flattened conv5).
      keypoints=0,                  # k > 0: x_t also holds conv k's spatial soft-argmax.
      inverse_hidden=512,
      # The angle and length heads also read both conv5 maps around the poke location
      # (needs feature_dim=0): validation angle top-1 9.5% against 5.3-7.4% without.
      local_heads=True,
      # The angle and length heads on a trunk of their own, beside the location head's: on
      # the shared trunk the length head stays near chance in the 2-D world (validation
      # top-1 14% against 50%, angle 35% against 47%, no-poke recall 0% against 81%, seed
      # 0; experiments/results/design_choices.md).
      split_trunk=True,
      # Location logits also from a small convolution over both conv5 maps, cell by cell
      # (needs local_heads): evidence that does not depend on how far the object moved.
      # On the main job's data validation location top-1 12.8% and 13.4% against 9.4% and
      # 10.4% without, location CE 3.26 and 3.27 against 3.87 and 3.76 (seeds 0 and 1;
      # experiments/results/design_choices.md).
      location_map=True,
      # The angle and length heads also read the offset from the location to the
      # soft-argmax of a learned goal map over the conv5 cells (needs local_heads).
      goal_offset=False,
      # g > 0: the angle and length heads also read both images' pixels in a g x g window
      # around the location, through convolutions of their own (0: off).
      glimpse=0,
      # c > 0: the location logits also get a map at half the image's resolution, from
      # convolutions of c channels over both images' pixels and their difference (0: off).
      pixel_map=0,
      # True (needs pixel_map): the angle and length heads also read the pixel map's
      # channels, resized to the location grid, in the 3 x 3 bins around the location.
      pixel_local=False,
      forward_hidden=1024,
      # True: the forward model predicts the change of the features, x_t+1 = x_t + f(x_t,
      # u) (models.poke_model.ForwardModel). On the main job's data it learns f = 0 (its
      # L_fwd equals `forward_unchanged`) and location top-1 is 11.5% against 13.5%; off,
      # all of x_t+1 from scratch, as the paper's.
      forward_residual=False,
      fwd_weight=0.1,               # lambda: 0.1 joint model, 0 inverse-only.
      dropout=0.0,                  # On the inverse model's hidden units, in training.
      dtype='float32',              # Compute dtype (parameters stay float32).
      pool='slices',                # Max-pooling as strided slices or 'window' (models.max_pool).
      # conv1 as one strided convolution ('direct') or as a stride-1 convolution over
      # the image's stride x stride blocks ('space_to_depth'): the same function and
      # parameters (models.poke_model.SpaceToDepthConv).
      conv1='direct',
  ))


def train_config() -> ml_collections.ConfigDict:
  return ml_collections.ConfigDict(dict(
      data_dir='',                  # '' is WORKDIR/data (generated there if missing).
      num_examples=0,               # Pairs of the train split trained on: its first N (the
                                    # split is stored in hashed-key order); 0: all.
      batch_size=64,
      num_steps=800,                # The main job's 5 minutes of training on 2 CPU cores.
      learning_rate=1e-3,
      warmup_steps=100,
      schedule='cosine',            # 'cosine' or 'constant' (after warmup).
      grad_clip=1.0,
      weight_decay=0.0,             # AdamW's decoupled decay on kernels (0: Adam).
      # Far goals: with goal_pokes K > 1, a share goal_fraction of the pairs whose poke
      # moved something (and that are not their episode's last) show as after-image the
      # scene 2 to K pokes later in the same episode, labelled with the first poke
      # (input_pipeline.Goals); the forward term skips them. 1: every goal one poke
      # away, as in the paper.
      goal_pokes=1,
      goal_fraction=0.5,
      augment='none',               # A group of the arena's symmetries moving each pair:
                                    # 'none', 'mirror', 'flips' or 'dihedral'
                                    # (data/symmetry.py, training/augment.py).
      log_every=50,
      eval_every=500,
      eval_batch_size=64,
      eval_batches=20,              # Per periodic evaluation (0: the whole split), spread
                                    # over the split (`trainer.validation_batches`); the
                                    # final evaluation always reads the whole split.
      checkpoint_every=500,
      keep_checkpoints=3,
      # The parameters of the periodic validation with the lowest `best_metric` are kept
      # in WORKDIR/best (what `evaluate` loads by default, eval.checkpoint='best'): a run
      # trained past the point where its validation loss stops falling keeps the model of
      # that point. '' keeps none.
      best_metric='loss',
      # Early stopping: training ends once this many periodic validations in a row have
      # not improved on the best `best_metric` (0: it runs all num_steps).
      patience=0,
      # Resuming a run with a config that differs from its config.json (outside `eval`)
      # is an error unless this is set; then the change goes to config_changes.jsonl.
      resume_with_changes=False,
      data_on_device='auto',        # 'device', 'host' or 'auto' (device if it fits max_device_bytes).
      max_device_bytes=4 * 2**30,   # Per device; on a CPU, for all its devices' copies.
  ))


def eval_config() -> ml_collections.ConfigDict:
  """Closed-loop evaluation (`python -m poke_jax.experiments.evaluate`)."""
  return ml_collections.ConfigDict(dict(
      suites=('near', 'far', 'single', 'poked', 'pose', 'novel', 'distractors', 'obstacle'),
      checkpoint='best',            # 'best' (WORKDIR/best, where training kept one) or 'latest'.
      planners=('greedy', 'forward_search', 'blob', 'random', 'oracle'),
      num_episodes=64,              # Tasks per suite (the same for every planner).
      max_pokes=10,
      pools='all',                  # Object pools the tasks spread over ('all' or '0,2').
      # The suites of one poke budget (near and far; single and poked) as one batch of
      # episodes: 'always', 'never' or 'auto' (on an accelerator, where a physics step
      # costs about the same for 30 episodes as for 1,000; not on a CPU, where a batch
      # costs its size and the merged one runs as long as its longest suite).
      batch_suites='auto',
      # The pipeline compiles the evaluation's programs in a thread while it trains:
      # 'auto' (on an accelerator, where the training leaves the host's cores idle; on a
      # CPU the compiling would take them), 'always' or 'never'.
      compile_early='auto',
      seed=0,
      success_distance=0.03,        # m: an episode succeeds if the object ends this close.
      oracle_stop=0.01,             # m: the oracle and blob planners stop this close.
      # Fraction of the distance the oracle's push (slide-on included) aims for: short
      # of the goal, as a repeated push mends an undershoot better than an overshoot.
      oracle_gain=0.8,
      blob_stop=0.01,
      forward_search=dict(num_samples=48, num_uniform=16, temperature=1.0),
      # Greedy's decoding over the pair's views moved by a group of the arena's symmetries
      # ('none', 'mirror', 'flips' or 'dihedral'; poke_jax/data/symmetry.py), each head's
      # distribution the mean of the views'.
      symmetry='none',
      # Whether greedy and forward_search skip the location bins whose pokes left the
      # image unchanged since it last changed. The simulator is deterministic, so a poke
      # that meets nothing is otherwise decoded again and repeated to the budget's end;
      # off, the paper's planner (and blob, which has no such retry, is compared with it).
      retry_missed=False,
      # Greedy (and forward_search) stop when the decoded poke's 'no poke' probability
      # is at least this: 1/2, the more likely of poking and not (`most_likely_length`).
      stop_probability=0.5,
      filmstrips=2,                 # Episodes drawn per suite and planner.
      # MJX's kernels for the episodes' physics: 'jax' (any device), 'warp' (MuJoCo Warp's,
      # which need warp-lang; on a CUDA GPU) or 'auto' (warp where it can run, else jax).
      # The task sets are the same for both; their physics agree within the backends'
      # agreement tests, not bit for bit.
      mjx_impl='jax',
      # An optional short evaluation ending `python -m poke_jax.experiments.train` (0
      # episodes: none, the default: its XLA compiles alone take about 2 minutes on 2 CPU
      # cores, and `evaluate` does it in full).
      after_training=dict(suites=('near', 'far'), planners=('greedy', 'blob'),
                          num_episodes=0),
  ))


def _gpu_training(config: ml_collections.ConfigDict) -> None:
  """Data batches and training of the default model on one GPU (`gpu`, `sim2d`)."""
  config.data.batch_size = 1024
  config.train.batch_size = 256
  config.train.eval_batch_size = 256
  # On 100K pairs the validation loss is lowest after 1,000 to 2,000 steps of 256 and
  # climbs after (experiments/results/poker_gpu.md); the best of the validations every
  # 250 steps is kept (train.best_metric).
  config.train.num_steps = 3000
  config.train.warmup_steps = 200
  config.train.log_every = 100
  config.train.eval_every = 250
  config.train.checkpoint_every = 500


def get_config(variant: str = 'default') -> ml_collections.ConfigDict:
  config = ml_collections.ConfigDict()
  config.variant = variant
  config.seed = 0
  config.sim = sim_config()
  config.render = render_config()
  config.data = data_config()
  config.model = model_config()
  config.train = train_config()
  config.eval = eval_config()
  config.demo = ml_collections.ConfigDict(dict(num_worlds=8, num_pokes=2))
  if variant == 'default':
    pass
  elif variant == 'tiny':
    config.sim.objects = 'cube,block,can,hammer'
    config.sim.num_objects = 2
    config.sim.push_steps = 60
    config.sim.settle_steps = 100
    config.render.height = config.render.width = 32
    config.demo.num_worlds = 16         # = tests/conftest.BATCH: show_world shares its programs.
    config.demo.num_pokes = 1
    config.data.num_pokes = 96
    config.data.pokes_per_episode = 3
    config.data.batch_size = 16
    config.data.no_poke_fraction = 0.1
    config.model.encoder.features = (8, 16, 16, 16, 16)
    config.model.feature_dim = 32
    config.model.local_heads = False
    config.model.location_map = False
    config.model.inverse_hidden = 64
    config.model.forward_hidden = 64
    config.train.batch_size = 8
    config.train.num_steps = 6
    config.train.log_every = 2
    config.train.eval_every = 4
    config.train.eval_batch_size = 4
    config.train.eval_batches = 1
    config.train.checkpoint_every = 2
    config.train.warmup_steps = 2
    config.eval.num_episodes = 2
    config.eval.max_pokes = 8           # Enough for the oracle to reach far goals.
    config.eval.forward_search.num_samples = 4
    config.eval.forward_search.num_uniform = 4
    config.eval.filmstrips = 1
    config.eval.after_training.num_episodes = 2
    config.eval.batch_suites = 'always'  # As on a GPU, so that the tests run it.
  elif variant == 'paper':
    config.render.height = config.render.width = 227
    config.model.encoder = ml_collections.ConfigDict(dict(
        features=(96, 256, 384, 384, 256), conv1_kernel=11, conv1_stride=4, conv2_kernel=5,
        pools=(1, 2, 5)))
    config.model.feature_dim = 0          # x_t is AlexNet's pool5 (6 x 6 x 256).
    config.model.local_heads = False      # The paper's heads: angle given location by FC,
    config.model.split_trunk = False      # all three on one trunk.
    config.model.location_map = False
    config.model.inverse_hidden = 1024
    config.model.forward_hidden = 1024
    config.model.dtype = 'bfloat16'
    # The same conv1 (function and parameters) as a stride-1 convolution over the image's
    # 4 x 4 blocks: the training step runs 1.54x as fast on one H100 (26,514 against
    # 17,242 samples/s; PyTorch's 16,457 in the same call: experiments/results/benchmarks.md).
    config.model.conv1 = 'space_to_depth'
    config.train.batch_size = 256
    config.train.eval_batch_size = 256
    # On 100K pairs the validation loss is lowest after 1,500 to 2,000 steps of 256 and
    # climbs steeply after (experiments/results/pipeline_paper_gpu.md): training ends
    # three validations after the best (train.patience), num_steps a bound.
    config.train.num_steps = 20000
    config.train.patience = 3
    config.train.learning_rate = 1e-4
    config.data.num_pokes = 100_000
  elif variant == 'gpu':
    config.data.num_pokes = 100_000
    _gpu_training(config)
  elif variant in ('sim2d', 'sim2d_cpu'):
    config.sim.world = 'plane'
    config.sim.objects = 'train'          # The plane world's library: the rectangle.
    config.sim.num_objects = config.sim.min_objects = 1
    config.sim.push_steps = 10            # The force acts for 40 ms.
    config.sim.poke_length = (0.02, 0.10)  # Above data.no_poke_distance; 8 mm a bin.
    config.data.no_poke_distance = 0.015   # Below the shortest poke's 2 cm.
    # A 2 cm reach, as a 2 cm fingertip's: a poke decoded at a location bin's centre
    # (a 3.3 cm square) beside the 5 cm wide rectangle still touches it.
    config.sim.poke_reach = 0.02
    # The study's models as measured (sim_study_cpu.md): no location map.
    config.model.location_map = False
    config.render.camera = 'top'
    config.render.shadows = False
    # 100,800 training pairs (5% of the episodes each for validation and test): the
    # study's 10K, 20K and 100K are the first pairs of this one train split.
    config.data.num_pokes = 112_000
    _gpu_training(config)
    config.eval.suites = ('far', 'near')
    config.eval.planners = ('greedy', 'blob', 'random', 'oracle')
    if variant == 'sim2d_cpu':          # The study in under 30 minutes on 2 CPU cores.
      config.render.height = config.render.width = 32
      config.model.encoder.features = (16, 32, 32, 32, 32)
      config.model.inverse_hidden = config.model.forward_hidden = 256
      config.data.batch_size = 512
      config.train.batch_size = config.train.eval_batch_size = 64
      config.train.num_steps = 1500
      config.train.warmup_steps = 100
      config.train.eval_every = 250
      config.eval.num_episodes = 64
  else:
    raise ValueError(f'unknown config variant {variant!r}: choose default, tiny, paper, gpu, '
                     f'sim2d or sim2d_cpu')
  config.lock()
  return config
