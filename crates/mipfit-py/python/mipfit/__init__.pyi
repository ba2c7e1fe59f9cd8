"""Type stubs of the mipfit package (the extension module mipfit._mipfit)."""

import os
from typing import Any, Callable, Dict, List, Literal, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, "os.PathLike[str]"]

class MipfitError(Exception):
    """Base class of mipfit's errors."""

class InvalidInputError(MipfitError):
    """Corrupt, unsupported or inconsistent input, a bad argument, or an output that exists."""

class MipfitIOError(MipfitError):
    """A file that cannot be read or written (missing, a directory, permission, disk full)."""

class ResourceLimitError(MipfitError):
    """The work would need more memory than the limit; refused before it starts."""

class Chain:
    """A fitted MIP chain of lobe parameters (level 0 is the input)."""

    @property
    def levels(self) -> List[npt.NDArray[np.float32]]:
        """Per level, H×W×4: unit normal (x, y, z; tangent space, +Y up) and the stored
        sharpness (GGX: α = ρ²; Blinn-Phong: the power), as the chain's KTX2 stores them."""
    @property
    def ks(self) -> List[npt.NDArray[np.float32]]:
        """Per level, H×W: the specular scale k."""
    @property
    def roughness(self) -> List[npt.NDArray[np.float32]]:
        """Per level, H×W: perceptual roughness ρ (glTF's metallicRoughness G)."""
    @property
    def aniso(self) -> Optional[List[npt.NDArray[np.float32]]]:
        """None for isotropic lobes, else per level H×W×3: direction (d_x, d_y) and strength s
        (KHR_materials_anisotropy)."""
    @property
    def info(self) -> Dict[str, str]:
        """Metadata: brdf, lobe, method, error_integral, input_convention, power_source and the
        chain's further mipfit.* keys (e.g. distantLevel)."""
    @property
    def size(self) -> Tuple[int, int]:
        """Width and height of level 0."""
    def __len__(self) -> int: ...
    def save(self, path: PathLike, *, force: bool = False) -> List[str]:
        """Writes the chain as KTX2 with its companions, each atomically; refuses an existing
        output unless force. Returns the paths written."""
    def export(
        self,
        path: PathLike,
        format: Literal["ktx2", "ktx2-uastc", "dds", "png"],
        *,
        bits: Literal[8, 16] = 8,
        bc7: bool = False,
        rdo: bool = False,
        zstd: Optional[int] = None,
        pack_mr: Optional[PathLike] = None,
        force: bool = False,
    ) -> List[str]:
        """Engine files from the chain's own levels, as ``mipfit export``: normals and
        perceptual roughness (and the anisotropy texture of an anisotropic chain) as KTX2
        RGBA8/R8, KTX2 UASTC (libktx; ``rdo``, ``zstd`` 1-22), DDS BC5 or BC7 (``bc7``) + BC4,
        or PNG per level (``bits`` 8 or 16). ``path`` has the format's extension; the other
        files are named after it. ``pack_mr``: a metallic-roughness image whose G takes the
        roughness (KTX2 formats). Atomic; refuses existing outputs unless force. Returns the
        paths written."""

def fit(
    normal: Union[PathLike, npt.NDArray[np.generic]],
    *,
    roughness: Optional[float] = None,
    power: Optional[float] = None,
    roughness_map: Union[PathLike, npt.NDArray[np.floating], None] = None,
    gloss_map: Optional[PathLike] = None,
    map_channel: Literal["auto", "r", "g", "b", "a"] = "auto",
    brdf: Literal["ggx", "blinn-phong"] = "ggx",
    lobe: Literal["iso", "aniso"] = "iso",
    normal_y: Literal["up", "down"] = "up",
    objective: Literal["sampled", "texel"] = "sampled",
    method: Literal["fit", "linear", "toksvig", "vmf", "vmf-half", "godot", "ea", "clean"] = "fit",
    error: Literal["eq4", "eq3"] = "eq4",
    fix_invalid: bool = False,
    ks: float = 1.0,
    threads: Optional[int] = None,
    max_memory: Optional[int] = None,
    progress: Optional[Callable[[int, int], object]] = None,
) -> Chain:
    """Fits a MIP chain, as ``mipfit fit`` does with the same options.

    normal: a path, or an array H×W×C (C = 2, 3 or 4; uint8 or uint16 encoded as v/max·2−1,
        or float vectors). With C = 2, z is reconstructed.
    roughness / power / roughness_map / gloss_map: where level 0's sharpness comes from (at
        most one; default the CLI's power 64). roughness_map is a path or, with an array
        normal, an H×W array of perceptual roughness in [0, 1].
    method: "fit" (mipfit's fit), or a closed-form baseline of the lobe model (GGX: linear,
        vmf, toksvig, vmf-half, godot, ea; Blinn-Phong: linear, toksvig, vmf, clean).
    error: the error integral fitted, eq4 (over half vectors) or eq3 (over light and view).
    threads: size of the fit's thread pool (default all cores); the output does not depend on it.
    max_memory: bytes the fit may need (default 75 % of physical memory); larger inputs raise
        ResourceLimitError before any work.
    progress: called as progress(done, total) about every 100 ms and once at the end, from the
        calling thread. The GIL is released while the fit runs.
    """

def eval(
    normal: Union[PathLike, npt.NDArray[np.generic]],
    chain: Union[Chain, PathLike],
    *,
    image: bool = False,
    texels: int = 48,
    error: Literal["eq4", "eq3"] = "eq4",
    normal_y: Optional[Literal["up", "down"]] = None,
    fix_invalid: bool = False,
    max_memory: Optional[int] = None,
) -> Dict[str, Any]:
    """Scores a chain against the normal map it was made from, beside the closed-form
    baselines of its lobe model: the dict of ``mipfit eval --json`` (per level the independent
    estimator's errors; with image=True the image measure of SPEC §8 under "image").

    normal is read with the chain's own convention unless normal_y restates it; a map the chain
    was not made from raises InvalidInputError. texels: most texels scored per level.
    """

def batch(
    source: PathLike,
    out: PathLike,
    *,
    jobs: int = 1,
    cache: Optional[PathLike] = None,
    options: Optional[Dict[str, Any]] = None,
    max_memory: Optional[int] = None,
    progress: Optional[Callable[[int, int], object]] = None,
    client: Union[Any, Literal["local"], None] = None,
) -> Dict[str, Any]:
    """Batch cooking, as ``mipfit batch``: source is a JSON manifest
    ({"defaults": {...}, "jobs": [{"normal": ..., "name": ..., ...}]}) or a folder of normal
    maps (with options, a dict of the manifest's keys, for all of them). Writes NAME.ktx2 per
    job into out, each cached under the SHA-256 of its inputs' bytes, options and the algorithm
    version (cache: default out/.mipfit-cache), and batch-report.json. A failed job is
    reported and the others run; returns the report (per job also the image measure of SPEC
    §8 under figures["image"] where the options set "image": True). progress(done, total)
    counts jobs.
    With client (a distributed.Client), every job is one Dask task run by a worker; the cache
    folder must be one every worker sees. client="local" starts the embedded default, a
    distributed.LocalCluster of worker processes on 127.0.0.1. Outputs are byte-identical to a
    serial run.
    """

def gltf(
    src: PathLike,
    dst: PathLike,
    *,
    lobe: Literal["iso", "aniso"] = "iso",
    no_fallback: bool = False,
    max_size: Optional[int] = None,
    force: bool = False,
    threads: Optional[int] = None,
    max_memory: Optional[int] = None,
    progress: Optional[Callable[[int, int], object]] = None,
) -> Dict[str, Any]:
    """As ``mipfit gltf``: every material of src (.gltf with its files, or .glb) with a
    normalTexture gets the GGX chain fitted from its normal map and roughness, written as UASTC
    KTX2 (KHR_texture_basisu) with every level, into dst (.glb embeds everything, .gltf writes
    files beside it); everything else is kept as it was. lobe="aniso" also writes
    KHR_materials_anisotropy. no_fallback drops the PNG fallback source; max_size downsizes
    each normal map before fitting. URIs outside src's folder and network URIs are refused;
    every file is written atomically, existing outputs are refused unless force. Returns the
    dict of ``mipfit gltf --json``. progress(done, total) counts fit work units; the total
    grows as each normal map's fit starts."""

def read_chain(path: PathLike) -> Chain:
    """Reads a chain written by ``mipfit fit`` or Chain.save (with its companions)."""
