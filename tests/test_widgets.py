"""figure_widget: every picture drawn in advance, switched by client-side links.

The browser half (a slider move in the offline HTML changes the picture) is
in tests/test_browser.py; here the widget's structure and its PNG records.
"""
import doctest
import io
import subprocess
import sys

import ipywidgets as widgets
import matplotlib.pyplot as plt
import pytest
from _support import widgets as robocal_widgets
from _support.widgets import DPI_KEY, FONT_PT_KEY, figure_widget, png_text, shown_image


def draw_line(k=1, label="a"):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, k])
    ax.set_title(label)
    return fig


def test_docstring_examples():
    assert doctest.testmod(robocal_widgets).failed == 0


def test_draws_every_combination_and_closes_figures():
    calls = []

    def draw(k=1, label="a"):
        calls.append((k, label))
        return draw_line(k, label)

    before = len(plt.get_fignums())
    box = figure_widget(draw, k=widgets.IntSlider(value=2, min=1, max=3), label=["a", "b"])
    assert calls == [(1, "a"), (1, "b"), (2, "a"), (2, "b"), (3, "a"), (3, "b")]
    assert box.figure_keys == calls
    assert len(plt.get_fignums()) == before   # nothing left for the inline backend
    k, label, stack = box.children
    # the IntSlider became a selection over its integers, at the same value
    assert isinstance(k, widgets.SelectionSlider) and list(k.options) == [1, 2, 3]
    assert k.value == 2 and k.description == "k" and label.description == "label"
    assert robocal_widgets.WIDGET_CLASS in box._dom_classes
    pictures = {bytes(shown_image(box).value)}
    for index in (0, 2):
        k.index = index
        pictures.add(bytes(shown_image(box).value))
    label.index = 1
    pictures.add(bytes(shown_image(box).value))
    assert len(pictures) == 4   # each choice shows its own picture


def test_links_tie_each_control_to_every_stack_of_its_level():
    box = figure_widget(draw_line, k=[1, 2, 3], label=["a", "b"])
    k, label, outer = box.children
    inner = list(outer.children)
    assert len(inner) == 3 and all(len(s.children) == 2 for s in inner)
    pairs = {(link.source[0].model_id, link.source[1], link.target[0].model_id, link.target[1])
             for link in box.links}
    expected = {(k.model_id, "index", outer.model_id, "selected_index")}
    expected |= {(label.model_id, "index", s.model_id, "selected_index") for s in inner}
    assert pairs == expected
    # the picture for (k=3, label="b") sits where the indices point
    assert box.figure_keys.index((3, "b")) == 2 * 2 + 1
    assert outer.selected_index == k.index and inner[0].selected_index == label.index


def test_pictures_record_their_smallest_font():
    box = figure_widget(lambda k=1: _titled(k), k=[1, 2], dpi=80)
    text = png_text(bytes(shown_image(box).value))
    assert float(text[FONT_PT_KEY]) == pytest.approx(7.0)
    assert float(text[DPI_KEY]) == 80.0


def _titled(k):
    fig, ax = plt.subplots()
    ax.plot([0, k])
    ax.set_xlabel("x", fontsize=7)
    ax.tick_params(labelsize=12)
    ax.set_title("t", fontsize=14)
    return fig


def test_tick_labels_count_before_any_draw():
    fig, ax = plt.subplots()
    ax.plot([0, 1])
    ax.set_title("t", fontsize=14)
    ax.set_xlabel("x", fontsize=12)
    ax.tick_params(labelsize=6)
    assert robocal_widgets.smallest_font_pt(fig) == 6.0
    plt.close(fig)


def test_hidden_text_does_not_count():
    fig, ax = plt.subplots()
    ax.set_title("big", fontsize=20)
    ax.xaxis.set_visible(False)
    ax.yaxis.set_visible(False)
    assert robocal_widgets.smallest_font_pt(fig) == 20.0
    plt.close(fig)


def test_figure_hook_records_inline_pngs_only():
    fig = plt.figure(dpi=72)
    robocal_widgets.record_text_sizes(fig)
    robocal_widgets.record_text_sizes(fig)   # twice: still one wrapper
    fig.suptitle("s", fontsize=9)
    png = io.BytesIO()
    fig.canvas.print_figure(png, format="png")
    assert png_text(png.getvalue())[FONT_PT_KEY] == "9"
    assert png_text(png.getvalue())[DPI_KEY] == "72"
    svg = io.BytesIO()
    fig.canvas.print_figure(svg, format="svg")   # no PNG metadata forced on other formats
    assert svg.getvalue().lstrip().startswith(b"<?xml")
    plt.close(fig)


def test_quantized_png_keeps_the_record_and_is_smaller():
    full = robocal_widgets.figure_png(_titled(3))
    small = robocal_widgets.figure_png(_titled(3), colors=64)
    assert png_text(small)[FONT_PT_KEY] == png_text(full)[FONT_PT_KEY] == "7"
    assert len(small) < len(full)


def test_bad_controls_and_bad_draw_are_named():
    with pytest.raises(ValueError, match="^k: cannot make a control"):
        figure_widget(lambda k: None, k=object())
    with pytest.raises(ValueError, match="^x: a FloatSlider takes any value"):
        figure_widget(draw_line, x=widgets.FloatSlider())
    with pytest.raises(ValueError, match="^x: a FloatSlider takes any value"):
        figure_widget(draw_line, x=(0.0, 1.0))
    with pytest.raises(ValueError, match="k 10 x label 10 = 100 figures"):
        figure_widget(draw_line, k=list(range(10)), label=list("abcdefghij"))
    with pytest.raises(ValueError, match="^draw: expected it to return a matplotlib Figure"):
        figure_widget(lambda k=1: None, k=(1, 3))
    with pytest.raises(ValueError, match="^png: not PNG bytes"):
        png_text(b"GIF89a")


def test_import_robocal_stays_light():
    code = ("import sys, robocal; "
            "print(sorted(m for m in ('ipywidgets', 'matplotlib.pyplot') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
