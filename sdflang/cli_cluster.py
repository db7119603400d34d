"""`--scheduler ADDRESS` and `--workers N` of `render` and `mesh`/`contour`: the job on Dask
workers (sdflang/cluster.py, docs/cluster.md). The options keep their values in click's
context (as --import-path does), so that a command's own signature does not change; the
cluster is started when the job first needs it and closed with the command's context."""
from __future__ import annotations

import click

CLUSTER = "sdflang.cluster"  # click's context meta: {"scheduler": ..., "workers": ...}
OPEN = "sdflang.cluster.open"  # the command's Cluster, once started


def _keep(ctx, param, value):
    ctx.meta.setdefault(CLUSTER, {})[param.name] = value


def cluster_options(f):
    """`--scheduler ADDRESS` and `--workers N`."""
    f = click.option("--workers", type=click.IntRange(1, 512), metavar="N",
                     expose_value=False, callback=_keep,
                     help="run the job on N local Dask worker processes started for it "
                          "(docs/cluster.md)")(f)
    return click.option("--scheduler", metavar="ADDRESS", expose_value=False, callback=_keep,
                        help="run the job on the workers of the Dask scheduler at ADDRESS, "
                             "e.g. tcp://HOST:8786 (docs/cluster.md)")(f)


def requested() -> dict | None:
    """{"scheduler", "workers"} when the command was given either, else None; a usage error
    for both."""
    ctx = click.get_current_context(silent=True)
    given = (ctx.meta.get(CLUSTER) if ctx is not None else None) or {}
    if given.get("scheduler") is None and given.get("workers") is None:
        return None
    if given.get("scheduler") is not None and given.get("workers") is not None:
        raise click.UsageError("give --scheduler (a running cluster) or --workers (a local "
                               "one), not both")
    if given.get("scheduler") is not None and not given["scheduler"].strip():
        raise click.UsageError("--scheduler takes the scheduler's address, e.g. "
                               "tcp://HOST:8786")
    return given


def cluster():
    """The command's cluster (started on first use, closed with the command's context)."""
    from .cluster import Cluster, ClusterError

    ctx = click.get_current_context()
    root = ctx.find_root()
    if OPEN not in root.meta:
        where = requested()
        try:
            root.meta[OPEN] = root.with_resource(Cluster(scheduler=where["scheduler"],
                                                         workers=where["workers"]))
        except ClusterError as e:
            raise click.UsageError(str(e)) from None
    return root.meta[OPEN]


def not_for(what: str) -> None:
    """A usage error when --scheduler or --workers was given for `what`."""
    if requested() is not None:
        raise click.UsageError(f"--scheduler and --workers are not for {what}")


def _usable(backend: str, what: str) -> None:
    if backend != "opencl":
        raise click.UsageError(f"--scheduler and --workers {what} on OpenCL: not with "
                               f"--backend {backend}")


def renderer(serial):
    """render.render, or, with --scheduler or --workers, a function of its arguments that
    renders the frame in row bands on the cluster (cluster.render_bands)."""
    if requested() is None:
        return serial

    def on_cluster(scene, *, params=None, backend="opencl", device=None, progress=None,
                   aov=False, view="beauty", engine=None, **settings):
        from .cluster import ClusterError, checked, render_bands

        _usable(backend, "render")
        checked(scene, params, settings, view)  # a bad value before the cluster starts
        try:
            return render_bands(cluster(), scene, params, engine=engine, device=device,
                                progress=progress, aov=aov, view=view, **settings)
        except ClusterError as e:
            raise click.UsageError(str(e)) from None

    return on_cluster


def field(scene, params, backend, device, engine):
    """With --scheduler or --workers, the cluster's field (cluster.ClusterField) of `scene`
    with `params` (SdfError for a bad value), else None."""
    if requested() is None:
        return None
    from .cluster import ClusterError, ClusterField

    _usable(backend, "evaluate the field")
    values = scene.param_values(params)
    try:
        return ClusterField(cluster(), scene, values, device=device, engine=engine)
    except ClusterError as e:
        raise click.UsageError(str(e)) from None


def frames(scene, values: list, *, width, height, aa, backend, device, view, aov, engine):
    """An animation's frames (`values`: the plan, animation.plan) on the cluster: animation.Frame
    objects as the workers finish them, in any order (animation.Output.write stages them)."""
    from .animation import Frame
    from .cluster import ClusterError, iter_frames

    _usable(backend, "render")
    more = {"aa": aa} if view == "beauty" else {}  # a debug view at aa 1, as animation's
    try:
        c = cluster()
        for k, r in iter_frames(c, scene, values, engine=engine, device=device, aov=aov,
                                view=view, width=width, height=height, **more):
            yield Frame(k, values[k], r.rgba, r.engine, r.seconds, r.device, r.settings,
                        r.display, r.aov)
    except ClusterError as e:
        raise click.UsageError(str(e)) from None
