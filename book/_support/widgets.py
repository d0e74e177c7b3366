"""Interactive figures for the book's notebooks that also work without a kernel.

:func:`figure_widget` draws its figure once for every combination of its
controls' values and shows them in nested ``ipywidgets.Stack`` widgets whose
``selected_index`` is tied to the controls by ``ipywidgets.jslink``. The
pictures and the links are part of the widget state the executed notebook
stores, so in the built HTML (no kernel; the embedded widget manager runs the
links in the browser) moving a slider or choosing a dropdown value really
switches the figure, and in a live kernel the same widget works unchanged.
Controls must therefore offer a finite, small set of values: dropdowns,
selection sliders, integer sliders, or lists of values.

Every PNG written here, and every figure saved by a pyplot figure that went
through :func:`record_text_sizes` (the book's ``matplotlibrc`` installs it as a
``figure.hooks`` entry), carries its smallest font size in its metadata
(:data:`FONT_PT_KEY`, :data:`DPI_KEY`), so a browser test can check the text
size as displayed: ``pt * dpi / 72 * rendered width / PNG width`` pixels.

ipywidgets and matplotlib.pyplot are imported inside the functions, so
``import robocal`` does not import them.
"""
from __future__ import annotations

import functools
import io
import itertools
import math
import os
import zlib

from robocal._validate import check_int

__all__ = ['figure_png', 'figure_widget', 'with_text']


#: PNG text key: the smallest font size (points) of the figure's visible text.
FONT_PT_KEY = "robocal:min-font-pt"
#: PNG text key: the resolution (dots per inch) the figure was rendered at.
DPI_KEY = "robocal:dpi"
#: CSS class of every :func:`figure_widget` box (the browser test finds them by it).
WIDGET_CLASS = "robocal-figure-widget"
#: Most figures one :func:`figure_widget` precomputes (all of them land in the page).
MAX_FIGURES = 64


def smallest_font_pt(fig, drawn: bool = False) -> float:
    """Smallest font size (points) of the figure's visible, non-empty text.

    Titles, labels, tick labels, legends and annotations all count; ``nan``
    when the figure has no text. Tick labels get their text when the figure
    is drawn, so it is drawn first, unless ``drawn`` says that it was just
    drawn (saved) as it is.

    >>> import matplotlib.figure
    >>> fig = matplotlib.figure.Figure()
    >>> ax = fig.subplots()
    >>> _ = ax.set_title("a title", fontsize=12); _ = ax.text(0, 0, "note", fontsize=7)
    >>> smallest_font_pt(fig)
    7.0
    """
    from matplotlib.text import Text

    if not drawn:
        fig.draw_without_rendering()   # tick labels get their text when the figure is drawn
    sizes, todo = [], [fig]
    while todo:  # visible artists only: a hidden axis hides its tick labels
        artist = todo.pop()
        if not artist.get_visible():
            continue
        if isinstance(artist, Text) and artist.get_text().strip():
            sizes.append(artist.get_fontsize())
        todo.extend(artist.get_children())
    return float(min(sizes)) if sizes else math.nan


def text_metadata(fig, dpi: float, drawn: bool = False) -> dict[str, str]:
    """PNG text chunks recording the figure's smallest font size and the dpi
    (``drawn``: see :func:`smallest_font_pt`)."""
    pt = smallest_font_pt(fig, drawn)
    return {FONT_PT_KEY: "nan" if math.isnan(pt) else f"{pt:.3g}", DPI_KEY: f"{float(dpi):.6g}"}


def figure_png(fig, dpi: int = 100, colors: int | None = None) -> bytes:
    """PNG bytes of a matplotlib figure, which is then closed (not shown inline).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    dpi : int
        Resolution; a figure ``w`` inches wide becomes about ``w * dpi`` pixels
        (less after the tight bounding box).
    colors : int, optional
        Reduce the picture to this many palette colours (smaller files for
        line plots, e.g. 64); None keeps full colour.

    Returns
    -------
    bytes
        The PNG, with :data:`FONT_PT_KEY` and :data:`DPI_KEY` text chunks.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots()
    >>> png = figure_png(fig)
    >>> png[:4], png_text(png)[DPI_KEY]
    (b'\\x89PNG', '100')
    """
    import matplotlib.pyplot as plt

    if not callable(getattr(fig, "savefig", None)):
        raise ValueError(f"fig: expected a matplotlib figure, got {type(fig).__name__}")
    dpi = check_int(dpi, "dpi", minimum=1)
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
        meta = text_metadata(fig, dpi, drawn=True)   # saving drew it: one drawing, not two
    finally:
        plt.close(fig)
    if colors is None:
        return with_text(buf.getvalue(), meta)
    from PIL import Image, PngImagePlugin

    image = Image.open(io.BytesIO(buf.getvalue())).convert("RGB").quantize(int(colors))
    info = PngImagePlugin.PngInfo()
    for key, value in meta.items():
        info.add_text(key, value)
    out = io.BytesIO()
    image.save(out, format="png", optimize=True, pnginfo=info)
    return out.getvalue()


def with_text(png: bytes, text: dict[str, str]) -> bytes:
    """PNG bytes with ``text`` added as tEXt chunks (after the header; Latin-1 keys and values).

    >>> png = with_text(b"\\x89PNG\\r\\n\\x1a\\n" + _chunk(b"IHDR", bytes(13)) + _chunk(b"IEND", b""),
    ...                 {DPI_KEY: "100"})
    >>> png_text(png)
    {'robocal:dpi': '100'}
    """
    if png[:8] != b"\x89PNG\r\n\x1a\n" or png[12:16] != b"IHDR":
        raise ValueError("png: not PNG bytes (no PNG signature and header)")
    end = 8 + 12 + int.from_bytes(png[8:12], "big")      # the signature, then the IHDR chunk
    chunks = b"".join(_chunk(b"tEXt", key.encode("latin-1") + b"\0" + value.encode("latin-1"))
                      for key, value in text.items())
    return png[:end] + chunks + png[end:]


def _chunk(kind: bytes, data: bytes) -> bytes:
    """One PNG chunk: length, type, data, CRC of type and data."""
    return len(data).to_bytes(4, "big") + kind + data + zlib.crc32(kind + data).to_bytes(4, "big")


def png_text(png: bytes) -> dict[str, str]:
    """The tEXt chunks of PNG bytes (a small reader; no image decoding).

    >>> png_text(b"\\x89PNG\\r\\n\\x1a\\n")
    {}
    """
    if png[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("png: not PNG bytes (no PNG signature)")
    out, pos = {}, 8
    while pos + 8 <= len(png):
        length = int.from_bytes(png[pos:pos + 4], "big")
        kind = png[pos + 4:pos + 8]
        data = png[pos + 8:pos + 8 + length]
        if kind == b"tEXt" and b"\0" in data:
            key, value = data.split(b"\0", 1)
            out[key.decode("latin-1")] = value.decode("latin-1")
        if kind == b"IEND":
            break
        pos += 12 + length
    return out


def _print_with_text_sizes(print_figure, fig, *args, **kwargs):
    fmt = kwargs.get("format")
    if fmt is None and args and isinstance(args[0], str):
        fmt = args[0].rsplit(".", 1)[-1] if "." in args[0] else None
    if fmt is None or fmt.lower() != "png" or "metadata" in kwargs or not args:
        return print_figure(*args, **kwargs)
    dpi = kwargs.get("dpi") or fig.dpi
    if dpi == "figure":
        dpi = fig.dpi
    # printed once into memory, the record read off that drawing, then the PNG written out
    target, buf = args[0], io.BytesIO()
    result = print_figure(buf, *args[1:], **{**kwargs, "format": "png"})
    png = with_text(buf.getvalue(), text_metadata(fig, dpi, drawn=True))
    if isinstance(target, (str, os.PathLike)):
        with open(target, "wb") as out:
            out.write(png)
    else:
        target.write(png)
    return result


def record_text_sizes(fig) -> None:
    """Figure hook: PNGs saved from ``fig`` record its smallest font size.

    Meant for matplotlib's ``figure.hooks`` setting (the book's
    ``book/matplotlibrc`` lists ``_support.widgets:record_text_sizes``), so
    that the figures the notebook shows inline carry :data:`FONT_PT_KEY` and
    :data:`DPI_KEY` like those of :func:`figure_png`.

    >>> import matplotlib.pyplot as plt
    >>> fig = plt.figure(); record_text_sizes(fig); _ = fig.suptitle("t", fontsize=11)
    >>> buf = io.BytesIO(); fig.canvas.print_figure(buf, format="png", dpi=50)
    >>> png_text(buf.getvalue())[FONT_PT_KEY], png_text(buf.getvalue())[DPI_KEY]
    ('11', '50')
    >>> plt.close(fig)
    """
    canvas = fig.canvas
    original = canvas.print_figure
    if getattr(original, "_robocal_text_sizes", False):
        return
    wrapped = functools.partial(_print_with_text_sizes, original, fig)
    wrapped._robocal_text_sizes = True
    canvas.print_figure = wrapped


def _control(name: str, spec):
    """A selection control (one with ``index`` and ``options``) for ``spec``."""
    import ipywidgets as widgets

    if isinstance(spec, widgets.ValueWidget):
        control = spec
    elif isinstance(spec, (list, tuple)) and spec and not (
            isinstance(spec, tuple) and all(isinstance(s, (int, float)) for s in spec)):
        control = widgets.Dropdown(options=list(spec))
    else:
        control = widgets.interactive.widget_from_abbrev(spec)
        if control is None:
            raise ValueError(f"{name}: cannot make a control from {spec!r}; pass a widget, "
                             "a list of options or an integer (min, max[, step]) tuple")
    if isinstance(control, widgets.IntSlider):
        values = list(range(control.min, control.max + 1, control.step))
        slider = widgets.SelectionSlider(options=values, value=control.value,
                                         description=control.description)
        control.close()
        control = slider
    if not (hasattr(control, "index") and hasattr(control, "options")):
        raise ValueError(
            f"{name}: a {type(control).__name__} takes any value, so its figures cannot be "
            "drawn in advance; pass a few values instead, e.g. "
            "widgets.SelectionSlider(options=[...]) or a list")
    if not getattr(control, "description", ""):
        control.description = name
    return control


def _values(control) -> list:
    """The values of a selection control, in the order of its ``index``."""
    return [o[1] if isinstance(o, tuple) and len(o) == 2 else o for o in control.options]


def figure_widget(draw, /, dpi: int = 100, colors: int | None = 64,
                  max_figures: int = MAX_FIGURES, **controls):
    """Controls above a figure, with the figure drawn for every value in advance.

    ``draw`` runs once per combination of the controls' values (their
    product); the pictures sit in nested ``Stack`` widgets, and each control's
    ``index`` is ``jslink``-ed to the stacks of its level, so the browser
    switches pictures without Python: the widget works in the offline HTML
    of an executed notebook as in a live kernel.

    Parameters
    ----------
    draw : callable
        ``draw(**values) -> matplotlib.figure.Figure``; called with a value of
        every control (arguments without a control keep their defaults). It
        returns the figure instead of showing it.
    dpi : int
        Resolution of the pictures.
    colors : int or None
        Palette size of the pictures (see :func:`figure_png`); None: full colour.
    max_figures : int
        Refuse more combinations than this (each one is a picture in the page).
    **controls
        One per argument of ``draw``: a selection widget (``Dropdown``,
        ``SelectionSlider``, ``ToggleButtons``, ...), an ``IntSlider`` (becomes
        a ``SelectionSlider`` over its integers), a list of options (a
        dropdown; ``(label, value)`` pairs allowed) or an integer
        ``(min, max[, step])`` tuple. Continuous sliders are refused.

    Returns
    -------
    ipywidgets.VBox
        The controls, then the stack of pictures; ``.figure_keys`` lists the
        value combinations in drawing order and ``.links`` the jslinks.

    Raises
    ------
    ValueError
        A control that is not a finite selection, too many combinations, or a
        ``draw`` that does not return a figure.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> def draw(k=1, label="a"):
    ...     fig, ax = plt.subplots()
    ...     ax.plot([0, 1], [0, k])
    ...     return fig
    >>> box = figure_widget(draw, k=(1, 3), label=["a", "b"])
    >>> len(box.figure_keys), bytes(shown_image(box).value[:4])
    (6, b'\\x89PNG')
    """
    import ipywidgets as widgets

    if not callable(draw):
        raise ValueError(f"draw: expected a callable draw(**values) -> Figure, "
                         f"got {type(draw).__name__}")
    dpi = check_int(dpi, "dpi", minimum=1)

    made = {name: _control(name, spec) for name, spec in controls.items()}
    names = list(made)
    values = [_values(made[n]) for n in names]
    count = math.prod(len(v) for v in values)
    if count == 0:
        empty = [n for n, v in zip(names, values) if not v]
        raise ValueError(f"{', '.join(empty)}: a control without options")
    if count > max_figures:
        sizes = " x ".join(f"{n} {len(v)}" for n, v in zip(names, values))
        raise ValueError(f"controls: {sizes} = {count} figures to draw, more than "
                         f"max_figures={max_figures}; offer fewer values")
    keys, images = [], []
    for combo in itertools.product(*values):
        fig = draw(**dict(zip(names, combo)))
        if not hasattr(fig, "savefig"):
            raise ValueError(f"draw: expected it to return a matplotlib Figure, got "
                             f"{type(fig).__name__} for {dict(zip(names, combo))}")
        keys.append(combo)
        images.append(widgets.Image(value=figure_png(fig, dpi, colors), format="png"))

    # nest from the last control outwards: level j holds one Stack per prefix
    levels: list[list] = [[] for _ in names]
    nodes = images
    for j in range(len(names) - 1, -1, -1):
        n = len(values[j])
        stacks = [widgets.Stack(children=nodes[i:i + n], selected_index=made[names[j]].index)
                  for i in range(0, len(nodes), n)]
        levels[j] = stacks
        nodes = stacks
    root = nodes[0] if names else images[0]
    links = [widgets.jslink((made[names[j]], "index"), (stack, "selected_index"))
             for j in range(len(names)) for stack in levels[j]]
    box = widgets.VBox([*made.values(), root])
    box.add_class(WIDGET_CLASS)
    box.figure_keys = keys
    box.links = links
    return box


def shown_image(box):
    """The ``Image`` a :func:`figure_widget` shows for its controls' current values.

    In a browser the jslinks choose it; in Python (no front end) it is looked
    up from the controls' ``index`` values.
    """
    *controls, node = box.children
    for control in controls:
        node = node.children[control.index]
    return node
