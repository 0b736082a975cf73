"""`pixeldrive record`: drive the sim or a game on the screen into a frame dataset."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from ..sim import CAMERAS, DIFFICULTIES
from .common import (
    CAMERA_HELP,
    DIFFICULTY_HELP,
    SCREEN_HELP,
    HelpFormatter,
    add_screen_arguments,
    console,
    ctrl_c_at_step_boundary,
    progress_bar,
    set_threads,
    threads_arg,
)

# the sim's own options, refused with --source screen when set
_SIM_DEFAULTS = {"track_seed": 0, "difficulty": "normal", "camera": "chase", "laps": 1}


def add_parser(sub: argparse._SubParsersAction) -> None:
    fmt = HelpFormatter
    r = sub.add_parser(
        "record", help="record driving sessions into a frame dataset",
        description="Drive episodes and write every one into a dataset as it ends: the "
        "128×128 gray frames (each stored once), the actions, rewards, flags, timestamps and, "
        "from the sim, its ground truth. An episode is written under a temporary name and "
        "renamed when complete, so Ctrl-C or a crash loses at most the episode in progress. An "
        "existing dataset is appended to; --force replaces it. With --source screen a game on "
        "the screen is driven (see the screen options below and docs/torcs.md).",
        formatter_class=fmt)
    r.add_argument("--source", choices=("sim", "screen"), default="sim",
                   help="where the frames come from: the built-in sim, or a game on the screen "
                   "(Screen-v0: its frames as an agent sees them)")
    r.add_argument("--controller", choices=("expert", "road-follower", "random", "zero",
                                            "agent", "game"), default=None,
                   help="who drives: expert = the sim's scripted pure-pursuit driver (ground "
                   "truth; the default for the sim), road-follower = the game profile's "
                   "scripted pixel driver (the default for the screen), agent = a trained "
                   "agent's greedy policy (needs --checkpoint), game = the game's own driver "
                   "(a TORCS robot), its controls read off the HUD's control gauge")
    r.add_argument("--checkpoint", metavar="PATH|pretrained", default=None,
                   help="with --controller agent: a run folder, a checkpoint, or 'pretrained'; "
                   "the camera, frame size and stack come from its config")
    r.add_argument("--episodes", type=int, default=None,
                   help="episodes to record (default: 1, or as many as --seconds/--steps allow)")
    r.add_argument("--seconds", type=float, default=None, metavar="S",
                   help="stop after this much wall time in all (the episode it cuts short is "
                   "kept, ending there): the budget of a real-time game, whose episodes are long")
    r.add_argument("--steps", type=int, default=None, metavar="N",
                   help="stop after this many steps in all, as --seconds does")
    r.add_argument("--threads", type=threads_arg, default=None, metavar="N",
                   help="with --controller agent: torch CPU threads (default: torch's; 1 "
                   "beside other runs)")
    r.add_argument("--out", required=True, metavar="DIR", help="dataset folder (created, or "
                   "appended to)")
    r.add_argument("--force", action="store_true", help="replace an existing dataset in --out")
    r.add_argument("--track-seed", type=_tracks, default=_SIM_DEFAULTS["track_seed"],
                   metavar="SEED[,SEED...]",
                   help="track seed or named track (circle, oval, classic); several (0-49, "
                   "1,5,9) are drawn from at every reset (the sim, or the built-in window "
                   "--headless starts)")
    r.add_argument("--difficulty", choices=DIFFICULTIES, default=_SIM_DEFAULTS["difficulty"],
                   help=DIFFICULTY_HELP)
    r.add_argument("--camera", choices=CAMERAS, default=_SIM_DEFAULTS["camera"],
                   help=CAMERA_HELP)
    r.add_argument("--laps", type=int, default=_SIM_DEFAULTS["laps"], help="laps per episode")
    r.add_argument("--max-steps", type=int, default=None,
                   help="env steps before truncation (default: 3000 in the sim, the profile's "
                   "on the screen)")
    r.add_argument("--seed", type=int, default=0, help="reset seed of the first episode; "
                   "episode k uses seed + k")
    r.add_argument("--label", choices=("expert", "road-follower"), default=None,
                   help="store this driver's controls instead of the driver's while the "
                   "--controller drives (expert in the sim, road-follower on the screen, both "
                   "computed on the same frame): with an agent driving, the corrections DAgger "
                   "learns from (append them to the dataset the agent was trained on)")
    r.add_argument("--disturb", type=_sigmas, default=None, metavar="S[,A,B]",
                   help="add drifting noise of this standard deviation to the executed steer "
                   "(and accel, brake) while the dataset keeps the controller's commands: "
                   "expert data that shows recoveries, for behaviour cloning (e.g. 0.3)")
    r.add_argument("--raw", action="store_true", help="also store the colour picture of "
                   "every frame (the sim's 480×360 view, or the captured screen; about 20× "
                   "the space of the gray frames)")
    screen = r.add_argument_group("screen (--source screen)", SCREEN_HELP)
    r.set_defaults(screen_defaults=add_screen_arguments(screen))
    r.set_defaults(func=run_record)
def _tracks(value: str) -> int | str | list[int | str]:
    from ..sim.seeds import parse_seed_list

    try:
        parts = parse_seed_list(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if not parts:
        raise argparse.ArgumentTypeError("give a track seed or name")
    return parts[0] if len(parts) == 1 else parts


def _sigmas(value: str) -> tuple[float, float, float]:
    try:
        parts = [float(v) for v in value.split(",")]
    except ValueError:
        parts = []
    if len(parts) not in (1, 3) or any(not (0.0 <= p < 10.0) for p in parts):
        raise argparse.ArgumentTypeError(f"{value!r}: give one steer deviation (0.3) or three "
                                         "for steer, accel, brake (0.3,0.1,0), each ≥ 0")
    return (parts[0], 0.0, 0.0) if len(parts) == 1 else (parts[0], parts[1], parts[2])


def _labeller(args: argparse.Namespace, env, agent_cfg):
    """The controller whose answers are stored (--label), as an action of `env`, or None."""
    if args.label is None:
        return None
    from ..controllers import sim_controller

    expert = sim_controller(args.label, env, args.seed)
    if agent_cfg is not None and agent_cfg.discrete:
        return lambda obs: env.index_of(expert(obs))  # the nearest discrete action
    return expert


def _check_source_options(args: argparse.Namespace) -> None:
    """Options of the other source are refused, not silently ignored."""
    screen = args.source == "screen"
    other = _SIM_DEFAULTS if screen else args.screen_defaults
    given = [k for k, default in other.items() if getattr(args, k) != default
             and not (screen and k == "track_seed")]  # the built-in window takes a track seed
    if given:
        names = ", ".join("--" + k.replace("_", "-") for k in given)
        raise ValueError(f"{names}: only for --source {'sim' if screen else 'screen'}; leave "
                         f"{'them' if len(given) > 1 else 'it'} out or change --source")
    controllers = ("road-follower", "agent", "random", "game") if screen else ("expert", "random",
                                                                        "zero", "agent")
    if args.controller is not None and args.controller not in controllers:
        raise ValueError(f"--controller {args.controller} drives only the "
                         f"{'sim' if screen else 'screen'}; with --source {args.source} choose "
                         f"{', '.join(controllers)}")
    label = "road-follower" if screen else "expert"
    if args.label is not None and args.label != label:
        raise ValueError(f"--label {args.label} labels only the {'sim' if screen else 'screen'};"
                         f" with --source {args.source} it is --label {label}")
    if args.episodes is not None and args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {args.episodes}")


def run_record(args: argparse.Namespace) -> int:
    _check_source_options(args)
    if args.source == "screen":
        return _run_record_screen(args)
    import gymnasium as gym

    import pixeldrive  # noqa: F401  (registers Race-v0)

    from ..controllers import sim_controller
    from ..data import RecordingBudget, record, writer_for_env

    controller_name = args.controller or "expert"
    if (controller_name == "agent") != (args.checkpoint is not None):
        raise ValueError("--controller agent needs --checkpoint PATH, and --checkpoint is used "
                         "only with --controller agent")
    episodes = _episodes(args)
    view = {"camera": args.camera}
    agent_cfg = agent = None
    if args.checkpoint is not None:
        from ..saved import load_agent

        set_threads(args.threads)
        agent_cfg, agent, ckpt = load_agent(args.checkpoint)
        if agent_cfg.env.source != "sim" or agent_cfg.env.obs_type != "pixels":
            raise ValueError(f"{ckpt}: this agent was trained on {agent_cfg.env.source} "
                             f"{agent_cfg.env.obs_type} observations; recording needs a pixel "
                             "agent of the sim")
        e = agent_cfg.env
        view = {"camera": e.camera, "size": e.size, "stack": e.stack,
                "action_repeat": e.action_repeat}
        console.print(f"agent {agent_cfg.algorithm} from {ckpt} (camera {e.camera})")
    env = gym.make("pixeldrive/Race-v0", track_seed=args.track_seed, difficulty=args.difficulty,
                   laps=args.laps, max_steps=args.max_steps or 3000,
                   render_mode="rgb_array" if args.raw else None, **view)
    if args.disturb is not None:
        from ..envs import ControlDisturbance

        # under any discretization: the noise goes onto the continuous controls
        env = ControlDisturbance(env, args.disturb, seed=args.seed)
    if agent_cfg is not None and agent_cfg.discrete:
        from ..envs import DiscretizeControls

        d = agent_cfg.env.discrete
        env = DiscretizeControls(env, d.steer, d.accel, d.brake)
    budget = (RecordingBudget(env, steps=args.steps, seconds=args.seconds)
              if _budgeted(args) else None)
    env = budget or env
    writer = writer_for_env(
        args.out, env, source="sim", force=args.force, rewards="torcs",
        preprocessing={"renderer": "pixeldrive sim camera, gray", "camera": view["camera"],
                       "raw": "480x360 RGB render" if args.raw else None})
    controller = (sim_controller(controller_name, env, args.seed) if agent is None
                  else agent.greedy())
    meta = {"controller": controller_name, "checkpoint": args.checkpoint, "label": args.label,
            "disturbance": None if args.disturb is None else list(args.disturb)}

    def run(on_step, on_episode):
        return record(env, controller, episodes, label=_labeller(args, env, agent_cfg),
                      writer=writer, seed=args.seed, raw=args.raw, on_step=on_step,
                      on_episode=on_episode, meta=meta, budget=budget)
    with writer:
        return _record_with_progress(args.out, writer, episodes, run)


def _budgeted(args: argparse.Namespace) -> bool:
    return args.seconds is not None or args.steps is not None


def _episodes(args: argparse.Namespace) -> int | None:
    """--episodes, else 1 unless a --seconds or --steps budget sizes the recording."""
    return args.episodes if args.episodes is not None or _budgeted(args) else 1


def _run_record_screen(args: argparse.Namespace) -> int:
    from ..record_screen import ScreenRecordOptions, screen_recording
    from .common import screen_session

    if isinstance(args.track_seed, list):
        raise ValueError("--track-seed: the built-in window a screen recording starts drives "
                         "one track; give one seed")
    options = ScreenRecordOptions(
        args.out, screen_session(args, checkpoint=args.checkpoint, max_steps=args.max_steps,
                                 track_seed=args.track_seed, torch_threads=args.threads or 1),
        controller=args.controller or "road-follower", label=args.label, disturb=args.disturb,
        episodes=_episodes(args), steps=args.steps, seconds=args.seconds, seed=args.seed,
        force=args.force, raw=args.raw)
    with screen_recording(options, log=lambda line: console.print(line, markup=False)) as rec:
        return _record_with_progress(args.out, rec.writer, options.episodes, rec.run)


def _record_with_progress(out: str, writer, episodes: int | None,
                          run: Callable[[Callable, Callable], list]) -> int:
    """`run(on_step, on_episode)` with a progress line on stderr and Ctrl-C taken at a step
    boundary: the episodes finished stay, the one in progress is dropped."""
    with ctrl_c_at_step_boundary() as check_ctrl_c:
        if writer.existing_episodes:
            console.print(f"appending to {out} ({writer.existing_episodes} episodes there)")
        bar = progress_bar("record")
        task = bar.add_task("record", total=episodes, status="")

        def step(k: int, steps: int) -> None:
            check_ctrl_c()
            if steps % 50 == 0:
                bar.update(task, status=f"episode {k + 1}: step {steps}")

        def done(s) -> None:
            bar.advance(task)
            console.print(f"episode {s.index}: {s.steps} steps  return {s.total_reward:.1f}  "
                          f"→ {s.path.name}")
        try:
            with bar:
                run(step, done)
        except KeyboardInterrupt:
            console.print(f"[yellow]stopped: {len(writer.written)} finished episode(s) kept in "
                          f"{out}; the one in progress was dropped[/yellow]")
            raise
    console.print(f"{len(writer.written)} episode(s) written to {out}")
    return 0

