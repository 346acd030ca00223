"""What a scene may touch on disk: files inside its own folder, read only."""
from pathlib import Path


class Sandbox:
    def __init__(self, scene_path: Path):
        self.scene_path = Path(scene_path)
        self.folder = self.scene_path.resolve().parent

    def resolve(self, name: str) -> Path:
        """A path beside the scene; PermissionError (which every caller reports with the
        gr call and the scene's line) if it leaves the scene's folder or names no path
        at all: a NUL character, a name too long, a loop of symbolic links."""
        if "\0" in name:
            raise PermissionError(f"{name!r} holds a NUL character, which no file name may")
        try:
            path = (self.folder / name).resolve()
            path.exists()  # (raises for a name too long, which resolve lets through)
        except (OSError, RuntimeError) as e:  # (RuntimeError: pathlib's "Symlink loop")
            raise PermissionError(f"{name!r} names no file: {getattr(e, 'strerror', None) or e}") from None
        if path != self.folder and self.folder not in path.parents:
            raise PermissionError(f"{name!r} is outside the scene's folder {self.folder}")
        return path

    def display(self, path: Path) -> str:
        """A path as the user named the scene: relative when the scene was."""
        try:
            return str(self.scene_path.parent / path.relative_to(self.folder))
        except ValueError:
            return str(path)
