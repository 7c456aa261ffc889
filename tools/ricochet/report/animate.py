"""The animated GIF of a traverse, from the SIL's CSV log: a camera following the robot over the bars, a strip map
of the whole course, and a line of text (time, leap, phase, energy). Swings play 6x faster than real time,
take-offs at real speed and flights at half speed, so both the pumping and the catch can be seen. Drawn with Pillow
in palette mode (no colour quantisation per frame) over a world drawn once: a few ms a frame."""
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ricochet.sim import sil

FRAME_MS = 40                   # 25 frames a second
STEPS = {"TAKEOFF": 0.04, "FLIGHT": 0.02, "CATCH": 0.02}   # s of simulation per frame: take-off at real speed,
STEP_FAST = 0.25                # flight at half speed; swings and pumping 6.25x
VIEW_W_M = 10.0                 # width of the camera's view, m
WIDTH = 720
MAP_H = 34
TEXT_H = 22
# palette indices
BG, GRID, BAR, LINK_A, LINK_B, COM, TEXT, MAP_BG, RED, GRIP_OPEN = range(10)
PALETTE = [(255, 255, 255), (225, 225, 225), (0, 0, 0), (31, 119, 180), (255, 127, 14), (120, 120, 120),
           (20, 20, 20), (240, 240, 240), (214, 39, 40), (160, 160, 160)]


def frame_times(log):
    """Simulation times of the frames: fine steps through take-offs and flights, coarse elsewhere."""
    t, ph = log["t"], log["phase"].astype(int)
    step_of = np.full(len(sil.PHASES) + 1, STEP_FAST)
    for name, st in STEPS.items():
        step_of[sil.PHASES.index(name)] = st
    steps = step_of[np.clip(ph, 0, len(sil.PHASES))]
    slow = steps < STEP_FAST
    out, k, end = [], 0, t.size - 1
    while k <= end:
        out.append(k)
        step = steps[k]
        nk = int(np.searchsorted(t, t[k] + step - 1e-9))
        # never step over the start of a slow stretch
        nxt = k + 1 + np.flatnonzero(slow[k + 1:nk + 1]) if not slow[k] else []
        k = int(nxt[0]) if len(nxt) else max(nk, k + 1)
    if out[-1] != end:
        out.append(end)
    return np.array(out)


class Stamp:
    """Text from a monospaced font, each character rendered once as a 1-bit mask and pasted: FreeType per frame
    costs more than the rest of the frame (5..10 ms a line)."""

    def __init__(self, size=13):
        import matplotlib   # ships DejaVu Sans Mono
        path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSansMono.ttf"
        try:
            self.font = ImageFont.truetype(str(path), size)
        except OSError:
            self.font = ImageFont.load_default()
        l, t, r, b = self.font.getbbox("Mg_|")
        self.w, self.h = int(round(self.font.getlength("M"))), b
        self.cache = {}

    def _glyph(self, ch):
        g = self.cache.get(ch)
        if g is None:
            im = Image.new("L", (self.w + 2, self.h + 2), 0)
            ImageDraw.Draw(im).text((0, 0), ch, fill=255, font=self.font)
            g = self.cache[ch] = im.point(lambda v: 255 if v >= 110 else 0).convert("1")
        return g

    def draw(self, im, xy, text, colour):
        x, y = xy
        for ch in text:
            if ch != " ":
                im.paste(colour, (int(x), int(y)), self._glyph(ch))
            x += self.w


def write_gif(path, course, log, robot, n_leaps):
    """Writes the GIF; returns its number of frames."""
    bars = np.array(course.bars)
    scale = WIDTH / VIEW_W_M
    y_lo, y_hi = bars[:, 1].min() - 2.5, bars[:, 1].max() + 2.2
    view_h = int(round((y_hi - y_lo) * scale))
    height = TEXT_H + MAP_H + view_h
    x_min, x_max = bars[:, 0].min() - 2.0, bars[:, 0].max() + 2.0
    stamp = Stamp()
    pal = [c for rgb in PALETTE for c in rgb] + [0] * (768 - 3 * len(PALETTE))

    # the static world (grid, bars, their numbers) drawn once over the whole course; each frame crops its view
    world_w = int(np.ceil((x_max - x_min) * scale)) + WIDTH
    world = Image.new("P", (world_w, view_h), BG)
    world.putpalette(pal)
    dw = ImageDraw.Draw(world)

    def wpx(x, y):
        return ((x - x_min) * scale, (y_hi - y) * scale)
    for gx in range(int(np.floor(x_min)), int(np.ceil(x_max + VIEW_W_M)) + 1):   # a 1 m grid
        dw.line([wpx(gx, y_lo), wpx(gx, y_hi)], fill=GRID)
    for gy in range(int(np.floor(y_lo)), int(np.ceil(y_hi)) + 1):
        dw.line([wpx(x_min, gy), wpx(x_max + VIEW_W_M, gy)], fill=GRID)
    for j, (bx, by) in enumerate(course.bars):
        cx, cy = wpx(bx, by)
        dw.rectangle([cx - 4, cy - 4, cx + 4, cy + 4], fill=BAR)
        stamp.draw(world, (cx + 6, cy - 18), str(j), TEXT)
    # the strip map of the whole course
    map_scale = (WIDTH - 20) / (x_max - x_min)

    def mx(x):
        return 10 + (x - x_min) * map_scale
    strip = Image.new("P", (WIDTH, MAP_H), BG)
    strip.putpalette(pal)
    ds = ImageDraw.Draw(strip)
    ds.rectangle([0, 0, WIDTH, MAP_H - 2], fill=MAP_BG)
    my = MAP_H / 2
    for bx, by in course.bars:
        yy = my - (by - bars[:, 1].mean()) * 8
        ds.rectangle([mx(bx) - 2, yy - 2, mx(bx) + 2, yy + 2], fill=BAR)

    sx = log["tip_a_x"] + robot.l1 * np.sin(log["phi_a"])
    sy = log["tip_a_y"] - robot.l1 * np.cos(log["phi_a"])
    idx = frame_times(log)
    cam = float(log["com_x"][0])
    frames = []
    for k in idx:
        cam += 0.15 * (float(log["com_x"][k]) - cam)   # a smoothed follow: swings do not shake the picture
        x0 = min(max(cam - VIEW_W_M / 2, x_min), max(x_min, x_max - VIEW_W_M))
        ox = int(round((x0 - x_min) * scale))
        x0 = x_min + ox / scale
        im = Image.new("P", (WIDTH, height), BG)
        im.putpalette(pal)
        im.paste(strip, (0, TEXT_H))
        im.paste(world.crop((ox, 0, ox + WIDTH, view_h)), (0, TEXT_H + MAP_H))
        dr = ImageDraw.Draw(im)

        def px(x, y):
            return ((x - x0) * scale, TEXT_H + MAP_H + (y_hi - y) * scale)
        a, s, b = px(log["tip_a_x"][k], log["tip_a_y"][k]), px(sx[k], sy[k]), px(log["tip_b_x"][k], log["tip_b_y"][k])
        dr.line([a, s], fill=LINK_A, width=7)
        dr.line([s, b], fill=LINK_B, width=7)
        for (gx, gy), closed in ((a, log["grip_a"][k]), (b, log["grip_b"][k])):
            r = 4 if closed else 6
            dr.ellipse([gx - r, gy - r, gx + r, gy + r], outline=BAR if closed else GRIP_OPEN, width=2)
        dr.ellipse([s[0] - 4, s[1] - 4, s[0] + 4, s[1] + 4], fill=BAR)
        c = px(log["com_x"][k], log["com_y"][k])
        dr.ellipse([c[0] - 3, c[1] - 3, c[0] + 3, c[1] + 3], fill=COM)
        dr.rectangle([mx(x0), TEXT_H + 2, mx(x0 + VIEW_W_M), TEXT_H + MAP_H - 4], outline=GRID)
        rx = mx(log["com_x"][k])
        dr.ellipse([rx - 4, TEXT_H + my - 4, rx + 4, TEXT_H + my + 4], fill=RED)
        ph = int(log["phase"][k])
        name = sil.PHASES[ph] if 0 <= ph < len(sil.PHASES) else "?"
        held = int(log["bar"][k])
        e = "in the air" if held < 0 else f"E {log['energy'][k]:5.1f} J on bar {held}"
        speed = "x%g" % (STEPS.get(name, STEP_FAST) / (FRAME_MS * 1e-3))
        stamp.draw(im, (8, 4), f"t {log['t'][k]:5.1f} s  leap {max(int(log['leap'][k]), 0) + 1}/{n_leaps}  {name:8s} "
                               f"{e}  (speed {speed})", RED if name == "FAULT" else TEXT)
        frames.append(im)
    durations = [FRAME_MS] * len(frames)
    durations[-1] = 2000   # hold the last picture
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=durations, loop=0, optimize=False)
    return len(frames)
