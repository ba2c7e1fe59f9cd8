"""mipfit: specular MIP chains that stay correct at every distance.

Fits, per MIP level and texel, the lobe (GGX roughness or Blinn-Phong power, optionally
anisotropic) that best reproduces the shading of the normal-mapped texels under it, as
``mipfit fit`` does. Arrays in, arrays out::

    import mipfit
    chain = mipfit.fit("normal.png", roughness=0.4)          # GGX, isotropic
    chain.roughness[3]                                         # level 3, perceptual roughness
    chain.save("normal.mip.ktx2")                              # byte-identical to `mipfit fit`

Errors are subclasses of :class:`MipfitError` carrying the CLI's one-line messages.
"""

from ._mipfit import (
    Chain,
    InvalidInputError,
    MipfitError,
    MipfitIOError,
    ResourceLimitError,
    __version__,
    eval,
    fit,
    gltf,
    read_chain,
)

from . import _mipfit


def batch(source, out, *, jobs=1, cache=None, options=None, max_memory=None, progress=None,
          client=None):
    """Batch cooking, as ``mipfit batch`` (see the type stub for the arguments). With
    ``client`` (a ``distributed.Client``: a LocalCluster, a farm's scheduler, dask-jobqueue or
    dask-kubernetes) every job is one Dask task; the cache folder must then be one every
    worker sees. ``client="local"`` starts the embedded default, a ``distributed.LocalCluster``
    of worker processes on 127.0.0.1, for the run."""
    if client is None:
        return _mipfit.batch(source, out, jobs=jobs, cache=cache, options=options,
                             max_memory=max_memory, progress=progress)
    from ._farm import batch_on, local_client

    if isinstance(client, str) and client == "local":
        with local_client() as c:
            return batch_on(c, source, out, cache=cache, options=options,
                            max_memory=max_memory, progress=progress)
    return batch_on(client, source, out, cache=cache, options=options,
                    max_memory=max_memory, progress=progress)


__all__ = [
    "Chain",
    "InvalidInputError",
    "MipfitError",
    "MipfitIOError",
    "ResourceLimitError",
    "__version__",
    "batch",
    "eval",
    "fit",
    "gltf",
    "read_chain",
]
