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
    batch,
    eval,
    fit,
    read_chain,
)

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
    "read_chain",
]
