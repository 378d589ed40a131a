"""Type stubs of the compiled module isopath._native (see the docstrings in Rust)."""

from os import PathLike
from typing import Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

F32 = npt.NDArray[np.float32]
F64 = npt.NDArray[np.float64]
U32 = npt.NDArray[np.uint32]
Path = Union[str, PathLike]
Vec3 = Tuple[float, float, float]

class Scene:
    """A scene file's scene with the parameter values set on it."""

    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def spp(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def last_seconds(self) -> float:
        """Seconds spent in Rust by the last render, derivative or gradient call."""
    def shape_ids(self) -> List[str]: ...
    def parameters(self) -> List[Tuple[str, str, List[int]]]:
        """(name, kind, shape) of every differentiable parameter."""
    def set(self, name: str, value: Union[F32, "Grid", float]) -> None:
        """Set `ID.grid` (a (nz, ny, nx) float32 array or a Grid), a scalar motion, or a
        whole appearance parameter (`albedo:ID`, `specular:ID`, `roughness:ID`,
        `emitter:ID`: an array shaped as `parameters()` says, or a float), a light's
        motion (`light:ID:translate:x`, `light:ID:rotate:x`) or the camera's
        (`camera:translate:x`, `camera:rotate:y`, radians about a world axis through the
        camera): a float, the displacement from the loaded pose."""
    def get(self, name: str) -> Union[F32, float]: ...
    def grid(self, id: str) -> "Grid": ...
    def copy(self) -> "Scene": ...
    def render(self, spp: Optional[int] = None, seed: Optional[int] = None) -> F32:
        """A (height, width, 3) float32 image of linear RGB."""
    def derivative(
        self,
        param: str,
        direction: Optional[F32] = None,
        spp: Optional[int] = None,
        seed: Optional[int] = None,
        terms: str = "all",
        boundary_scale: Optional[float] = None,
        error: Optional[float] = None,
        budget: Optional[float] = None,
    ) -> F32:
        """The derivative image along one parameter, (height, width, 3) float32; with
        `error` (target relative RMSE) or `budget` (seconds) the samples per term and per
        pixel are chosen by a pilot."""
    def gradient(
        self,
        adjoint: F32,
        params: List[str],
        spp: Optional[int] = None,
        seed: Optional[int] = None,
        terms: str = "all",
        boundary_scale: Optional[float] = None,
    ) -> Dict[str, Union[F32, float]]:
        """∂Loss/∂π of every name in params, given ∂Loss/∂I."""

class Grid:
    """A dense grid SDF placed in a cube."""

    def __init__(self, values: F32, center: Vec3 = (0.0, 0.0, 0.0), half: float = 0.5, interpolation: str = "cubic") -> None: ...
    @staticmethod
    def load(path: Path, interpolation: str = "cubic") -> "Grid": ...
    def save(self, path: Path) -> None: ...
    @property
    def values(self) -> F32: ...
    @property
    def resolution(self) -> Tuple[int, int, int]: ...
    @property
    def interpolation(self) -> str: ...
    @property
    def voxel_size(self) -> float: ...
    @property
    def bounds(self) -> Tuple[Vec3, Vec3]: ...
    def node_positions(self) -> F64: ...
    def value(self, points: F64) -> F64: ...
    def upsampled(self, n: int) -> "Grid": ...
    def redistanced(self, band: float = 0.0) -> "Grid": ...

class Studio:
    """The `optimize` example's synthetic capture; an argument left as None takes the
    job's default (8 views at distance 2 with a 40° field of view, 64×64, albedo
    (0.7, 0.6, 0.5), environment 0.5, headlight 2, depth 2)."""

    def __init__(
        self,
        views: Optional[int] = None,
        center: Optional[Vec3] = None,
        distance: Optional[float] = None,
        fov: Optional[float] = None,
        size: Optional[Tuple[int, int]] = None,
        albedo: Optional[Vec3] = None,
        environment: Optional[float] = None,
        headlight: Optional[float] = None,
        max_depth: Optional[int] = None,
    ) -> None: ...
    @property
    def views(self) -> int: ...
    def eyes(self) -> List[Vec3]: ...
    def scene(self, view: int, grid: Grid) -> Scene: ...

def load(path: str, params: Optional[Dict[str, str]] = None) -> Scene: ...
def read_exr(path: Path) -> F32: ...
def write_exr(path: Path, image: F32) -> None: ...
def write_png(path: Path, image: F32) -> None: ...
def load_obj(path: Path) -> Tuple[F64, U32]: ...
def normalize_mesh(vertices: F64, triangles: U32, center: Vec3 = (0.0, 0.0, 0.0), half: float = 0.5, fill: float = 0.8) -> Tuple[F64, U32]: ...
def mesh_to_sdf(vertices: F64, triangles: U32, n: int, center: Vec3 = (0.0, 0.0, 0.0), half: float = 0.5) -> Grid: ...
def sdf_to_mesh(grid: Grid, cells: Optional[int] = None) -> Tuple[F64, U32]: ...
def chamfer(vertices_a: F64, triangles_a: U32, vertices_b: F64, triangles_b: U32, points: int = 10000, seed: int = 7) -> float: ...
def surface_metrics(
    vertices: F64, triangles: U32, target_vertices: F64, target_triangles: U32, points: int = 10000, seed: int = 7
) -> Dict[str, Union[float, int, bool]]: ...
def sphere_grid(n: int, radius: float, center: Vec3 = (0.0, 0.0, 0.0), half: float = 0.5) -> Grid: ...
def stream_seed(seed: int, iteration: int, view: int, purpose: int) -> int: ...
def view_batch(views: int, batch: int, iteration: int, seed: int) -> List[int]: ...
