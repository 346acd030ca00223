"""Progress at every 5%: a tqdm bar on a terminal, plain lines otherwise."""
import sys


class Progress:
    def __init__(self, label: str, quiet: bool = False, stream=None):
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self.bar = None
        if not quiet and self.stream.isatty():
            from tqdm import tqdm  # only a terminal needs it
            self.bar = tqdm(total=100, desc=label, unit="%", file=self.stream,
                            bar_format="{desc} {bar} {n:.0f}% [{elapsed}<{remaining}]")
        self.percent = 0

    def update(self, percent: int) -> None:
        if self.quiet:
            return
        if self.bar is not None:
            self.bar.update(percent - self.percent)
        else:
            print(f"{percent:3d}%", file=self.stream, flush=True)
        self.percent = percent

    def note(self, text: str) -> None:
        """A line of its own (above the bar on a terminal)."""
        if self.quiet:
            return
        if self.bar is not None:
            self.bar.write(text, file=self.stream)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
