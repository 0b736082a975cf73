"""A Tk window with a known title and known coloured rectangles, driven over stdin.

Run as a subprocess by the capture tests (Tk's main loop would block the test process).
Commands, one per line on stdin; each prints ``ok`` once the screen shows the change:
``fill <#rrggbb>`` paints the whole canvas one colour, ``move <x> <y>`` moves the window,
``hide`` unmaps it, ``quit`` exits. ``ready <window id>`` is printed once the window is on screen.
"""

from __future__ import annotations

import queue
import sys
import threading
import tkinter

# (x0, y0, x1, y1, colour) in canvas pixels. Asymmetric colours so a swapped channel order or a
# mirrored image cannot pass for the right one.
RECTS = [
    (0, 0, 100, 75, "#ff0000"),
    (100, 0, 200, 75, "#00ff00"),
    (0, 75, 100, 150, "#0000ff"),
    (100, 75, 200, 150, "#ff8000"),
    (20, 20, 40, 30, "#102030"),
]
WIDTH, HEIGHT = 200, 150


def main() -> None:
    title, x, y = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    root = tkinter.Tk()
    root.title(title)
    root.geometry(f"{WIDTH}x{HEIGHT}+{x}+{y}")
    root.resizable(False, False)
    canvas = tkinter.Canvas(
        root, width=WIDTH, height=HEIGHT, highlightthickness=0, borderwidth=0, bg="#000000"
    )
    canvas.place(x=0, y=0)
    for x0, y0, x1, y1, colour in RECTS:
        canvas.create_rectangle(x0, y0, x1, y1, fill=colour, outline="", width=0)

    commands: queue.Queue[str] = queue.Queue()

    def read_stdin() -> None:
        for line in sys.stdin:
            commands.put(line.strip())
        commands.put("quit")

    def reply(text: str) -> None:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()

    def poll() -> None:
        while not commands.empty():
            parts = commands.get().split()
            if not parts or parts[0] == "quit":
                root.destroy()
                return
            if parts[0] == "fill":
                canvas.delete("all")
                canvas.create_rectangle(0, 0, WIDTH, HEIGHT, fill=parts[1], outline="", width=0)
            elif parts[0] == "move":
                root.geometry(f"+{parts[1]}+{parts[2]}")
            elif parts[0] == "hide":
                root.withdraw()
            root.update()
            reply("ok")
        root.after(5, poll)

    threading.Thread(target=read_stdin, daemon=True).start()
    root.wait_visibility()
    root.update()
    reply(f"ready {root.winfo_id()}")
    root.after(5, poll)
    root.mainloop()


if __name__ == "__main__":
    main()
