"""``emds-lab --help``: the config groups and the composed config, in well under a second.

Hydra's own ``--help`` lists the config groups by copying its whole config repository
once per group (about 110 deep copies here, 1.5-2 s). This help reads the groups from
``conf/`` directly (the ``*_schema`` entries of the ConfigStore are the validation schemas,
not options) and composes the config once with Hydra's compose API, so the overrides given
with ``--help`` show in it as they do with Hydra's. ``--hydra-help`` is still Hydra's.
"""

from __future__ import annotations

from pathlib import Path

USAGE = """\
emds-lab: run one EMDS task, or a sweep of them with -m (configs in {conf_dir}).

  emds-lab [OVERRIDES...]             one run, e.g.  emds-lab task=fig1a seed=3
  emds-lab -m [OVERRIDES...]          a sweep, e.g.  emds-lab -m experiment=exp1
  emds-lab --cfg job [OVERRIDES...]   print the composed config and stop
  emds-lab --help [OVERRIDES...]      this help, with the config the overrides compose
  emds-lab --hydra-help               Hydra's flags (--multirun, --cfg, --info, ...)
"""


def help_flag(argv: list[str]) -> bool:
    """True when ``argv`` asks for the app's help (``--help`` / ``-h``)."""
    return any(a in ("--help", "-h") for a in argv)


def config_groups(conf_dir: Path) -> dict[str, list[str]]:
    """``{"task": ["fig1a", ...], "hydra/launcher": [...]}``: every group with YAML options."""
    groups: dict[str, list[str]] = {}
    for path in sorted(conf_dir.rglob("*.yaml")):
        group = path.parent.relative_to(conf_dir).as_posix()
        if group != ".":
            groups.setdefault(group, []).append(path.stem)
    return groups


def overrides_of(argv: list[str]) -> list[str]:
    """The overrides among the arguments (flags such as ``-m`` dropped)."""
    return [a for a in argv if not a.startswith("-")]


def render(conf_dir: Path, overrides: list[str], config_yaml: str) -> str:
    groups = config_groups(conf_dir)
    app = {g: o for g, o in groups.items() if not g.startswith("hydra/")}
    hydra_groups = {g: o for g, o in groups.items() if g.startswith("hydra/")}
    lines = [USAGE.format(conf_dir=conf_dir), "== Configuration groups (group=option) =="]
    lines += [f"{g}: {', '.join(o)}" for g, o in app.items()]
    lines += ["", "== Launchers and sweeper (beside Hydra's own) =="]
    lines += [f"{g}: {', '.join(o)}" for g, o in hydra_groups.items()]
    shown = f" with {' '.join(overrides)}" if overrides else ""
    lines += ["", f"== Config{shown} (override anything: key.sub=value) ==", config_yaml]
    return "\n".join(lines)


def app_help(conf_dir: Path, argv: list[str]) -> str:
    """The help text; raises what :func:`hydra.compose` raises for bad overrides."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    overrides = overrides_of(argv)
    with initialize_config_dir(str(conf_dir), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    return render(conf_dir, overrides, OmegaConf.to_yaml(cfg))


__all__ = ["app_help", "config_groups", "help_flag", "overrides_of", "render"]
