"""Type stubs of the native module `dina._dina` (arrays cross as little-endian bytes: f64
vertices, u32 faces and indices; `dina/__init__.py` turns them into numpy arrays)."""

from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

__version__: str

class DinaError(Exception):
    """An input dina cannot use, or a run that failed; the message says what to do."""

class Demo:
    @property
    def path(self) -> str: ...
    @property
    def is_hand(self) -> bool: ...
    def settings_json(self) -> str: ...
    def with_settings(self, settings: List[str]) -> "Demo": ...

def load_demo(path: str) -> Demo: ...
def parse_demo(text: str, path: str, meshes: Sequence[Tuple[str, bytes, bytes]]) -> Demo: ...
def builtin_mesh(name: str) -> Tuple[bytes, bytes]: ...
def builtin_names() -> List[str]: ...
def itf(demo: Demo) -> Dict[str, bytes]: ...
def run(
    demo: Demo,
    target: Union[str, Tuple[bytes, bytes]],
    target_name: str,
    target_transform: Optional[Sequence[float]] = None,
    seed: Optional[int] = None,
    preset: Optional[str] = None,
    variant: str = "dina",
    score: str = "all",
    record: Optional[str] = None,
    threads: Optional[int] = None,
) -> Dict[str, Any]: ...
def eval(
    manifest: str,
    out: str,
    shard: Optional[str] = None,
    no_cache: bool = False,
    keep_meshes: bool = False,
    progress: bool = False,
) -> Dict[str, Any]: ...
