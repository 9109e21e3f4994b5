"""``FrameStyle``: everything about the look of a synthetic broadcast frame, sampled per sport.

A style holds the *parameters* of a frame's appearance (surface colours and pattern, line
colours and wear, lighting and shadows, kits, boards, crowd, overlay, camera effects).  The
per-frame details drawn from them (player positions, crowd pixels, board texts, noise) come
from the generator's ``rng`` at render time, so one style renders many different frames.

Colours are BGR tuples of floats 0..255 (OpenCV order).  Lengths are metres, angles radians,
pixel sizes are at a 1280 px wide frame (scaled with the width).
"""
from __future__ import annotations

import colorsys
from dataclasses import dataclass, replace

import numpy as np

Colour = tuple[float, float, float]

SPORTS = ("soccer", "volleyball", "basketball", "ice_hockey", "tennis")

SURFACE_KINDS = ("grass", "synthetic", "wood", "ice", "clay", "hard")

# kit palette (BGR); white and near-white kits on purpose (they look like lines)
KIT_COLOURS: dict[str, Colour] = {
    "white": (245.0, 245.0, 245.0), "offwhite": (215.0, 225.0, 230.0), "black": (25.0, 25.0, 28.0),
    "red": (35.0, 30.0, 200.0), "maroon": (40.0, 25.0, 110.0), "blue": (170.0, 60.0, 25.0),
    "navy": (80.0, 30.0, 20.0), "sky": (230.0, 180.0, 110.0), "yellow": (30.0, 220.0, 245.0),
    "orange": (20.0, 120.0, 245.0), "green": (50.0, 120.0, 20.0), "purple": (130.0, 40.0, 110.0),
    "grey": (128.0, 128.0, 128.0), "pink": (180.0, 110.0, 245.0), "lime": (60.0, 235.0, 190.0),
}
REFEREE_COLOURS = ("black", "yellow", "pink", "lime", "red", "sky", "grey")

BOARD_WORDS = ("ALPHA", "NOVA", "ZENTRA", "KORU", "VELO", "MAXIS", "ORBIT", "PULSE", "TERRA",
               "QUANTA", "FIZZ", "AERO", "LUMEN", "BRAVO", "SOLIS", "VOLTA", "NEXO", "PRIMA",
               "#GOFORIT", "WWW.PLAY.COM", "SPORTS 24", "BANK ONE", "FLY AIR", "AUTO X")
TEAM_CODES = ("BRA", "MEX", "GER", "ARG", "FRA", "ESP", "ITA", "NED", "ENG", "POR", "USA", "JPN",
              "KOR", "CRO", "BEL", "URU", "COL", "CHI", "NGA", "GHA", "CAN", "SWE", "POL", "SUI")


def hsv(h: float, s: float, v: float) -> Colour:
    """BGR colour (0..255) from hue in degrees, saturation and value in 0..1."""
    r, g, b = colorsys.hsv_to_rgb((h % 360.0) / 360.0, float(np.clip(s, 0, 1)), float(np.clip(v, 0, 1)))
    return (255.0 * b, 255.0 * g, 255.0 * r)


def _c(rng: np.random.Generator, h: tuple[float, float], s: tuple[float, float],
       v: tuple[float, float]) -> Colour:
    return hsv(rng.uniform(*h), rng.uniform(*s), rng.uniform(*v))


@dataclass(frozen=True)
class Kit:
    """One team's (or official's) clothing colours (BGR)."""

    shirt: Colour
    shorts: Colour
    socks: Colour


@dataclass(frozen=True)
class FrameStyle:
    """Appearance parameters of one synthetic broadcast frame (see module doc)."""

    sport: str
    # ---- playing surface (field plane)
    surface_kind: str
    surface_colour: Colour
    court_colour: Colour | None
    """Colour of the lined playing area [0, L] x [0, W] when it differs from the surface margin
    (volleyball court vs free zone, tennis court vs surround); None: same as the surface."""
    zone_colours: tuple[Colour, ...]
    """Painted zones: basketball (key, centre circle, three-point area), ice hockey (crease)."""
    surround_colour: Colour
    """Ground outside the template surface (running track, concrete, arena floor)."""
    stripe_pattern: str
    """Mowing pattern: ``none``, ``straight``, ``checker`` or ``diagonal``."""
    stripe_width_m: float
    stripe_jitter: float
    """Relative random variation of each stripe's width (0 = regular)."""
    stripe_axis: int
    """0: stripe borders at constant X (across the pitch), 1: at constant Y (along it)."""
    stripe_angle: float
    stripe_contrast: float
    """Relative brightness difference between light and dark stripes."""
    plank_width_m: float
    plank_length_m: float
    texture_noise: float
    """Grain/colour noise of the surface albedo, grey levels (std)."""
    light_gradient: float
    """Relative brightness change across the field (linear, direction ``light_angle``)."""
    light_angle: float
    light_blotch: float
    """Relative std of the low-frequency brightness variation (clouds, floodlights, wear)."""
    reflection: float
    """Indoor floors / ice: strength of the bright floodlight reflections (0 = matte)."""
    roof_shadow: float
    """Brightness inside the stadium-roof shadow (1 = no roof shadow)."""
    roof_shadow_edge: tuple[float, float, float]
    """Shadow edge in field coordinates: (fraction along the width where it crosses the
    halfway line, angle of the edge to X, rad, step: second edge offset in m (0 = straight))."""
    sun_azimuth: float
    sun_elevation: float
    player_shadow: float
    """Brightness inside the players' shadows (1 = no shadows)."""
    # ---- painted lines
    line_colours: tuple[Colour, ...]
    """Colour of each line group (group 0 for most lines; see ``surface.line_groups``)."""
    line_wear: float
    """0..1: how much of the paint is faded in worn patches (opacity down to 1 - wear)."""
    line_speckle: float
    """0..1: fine random fading of line pixels."""
    # ---- players and officials
    n_players: int
    kits: tuple[Kit, ...]
    """Team A, team B, goalkeeper A, goalkeeper B, referee."""
    # ---- stadium
    board_gap_m: float
    """Distance of the advertising boards outside the template surface."""
    board_height_m: float
    board_colours: tuple[Colour, ...]
    board_text_colour: Colour
    stand_gap_m: float
    stand_base_m: float
    stand_angle: float
    stand_depth_m: float
    crowd_brightness: float
    seat_colour: Colour
    background_colours: tuple[Colour, Colour]
    """(top, bottom) of the arena background seen where no stands are."""
    # ---- broadcaster graphics
    overlay: bool
    overlay_corner: int
    """0 top-left, 1 top-right."""
    overlay_colours: tuple[Colour, Colour]
    team_codes: tuple[str, str]
    score: tuple[int, int]
    clock: str
    # ---- camera and transmission
    blur_kind: str
    """``none``, ``motion`` or ``defocus``."""
    blur_px: float
    blur_angle: float
    noise_sigma: float
    jpeg_quality: int
    """JPEG quality 40..95, 0 = no JPEG round trip."""
    colour_gains: Colour
    gamma: float
    contrast: float
    soft_border_px: float
    """Width of the surface mask's alpha ramp at a 1280 px wide frame (paper: 30..50)."""

    def with_(self, **changes) -> "FrameStyle":
        """A copy with some fields changed (``dataclasses.replace``)."""
        return replace(self, **changes)

    @classmethod
    def sample(cls, sport: str, rng: np.random.Generator) -> "FrameStyle":
        """A random style for ``sport`` (one of ``SPORTS``), reproducible from ``rng``."""
        if sport not in SPORTS:
            raise ValueError(f"no synthetic style for sport {sport!r}; known: {', '.join(SPORTS)}")
        u = rng.uniform
        d = _common(rng)
        d.update(_SURFACES[sport](rng))
        d["sport"] = sport
        d["kits"] = _kits(rng, sport)
        d["n_players"] = {"soccer": 25, "volleyball": 14, "basketball": 12, "ice_hockey": 14,
                          "tennis": 3}[sport]
        if sport != "soccer":  # indoor / smaller venues: boards nearer, stands steeper
            d["board_gap_m"] = u(0.0, 1.5)
            d["stand_gap_m"] = u(0.5, 3.0)
            d["stand_angle"] = np.radians(u(28.0, 40.0))
            d["stand_depth_m"] = u(12.0, 30.0)
        return cls(**d)


def _common(rng: np.random.Generator) -> dict:
    u = rng.uniform
    board_colours = tuple(hsv(h, u(0.6, 1.0), u(0.45, 0.95)) for h in rng.uniform(0, 360, 4))
    if rng.random() < 0.3:  # a white board (dark or white text)
        board_colours = board_colours + ((235.0, 235.0, 235.0),)
    blur = str(rng.choice(["none", "motion", "defocus"], p=[0.4, 0.35, 0.25]))
    codes = rng.choice(len(TEAM_CODES), 2, replace=False)
    return dict(
        court_colour=None, zone_colours=(), stripe_pattern="none", stripe_width_m=5.0,
        stripe_jitter=0.0, stripe_axis=0, stripe_angle=0.0, stripe_contrast=0.0,
        plank_width_m=0.07, plank_length_m=2.0, reflection=0.0,
        light_gradient=u(0.0, 0.2), light_angle=u(0, 2 * np.pi), light_blotch=u(0.0, 0.08),
        roof_shadow=1.0, roof_shadow_edge=(0.5, 0.0, 0.0),
        sun_azimuth=u(0, 2 * np.pi), sun_elevation=float(np.radians(u(25.0, 70.0))),
        player_shadow=u(0.45, 0.75) if rng.random() < 0.75 else 1.0,
        line_wear=u(0.0, 0.7) if rng.random() < 0.6 else 0.0,
        line_speckle=u(0.0, 0.35),
        board_gap_m=u(0.5, 3.0), board_height_m=u(0.85, 1.0), board_colours=board_colours,
        board_text_colour=(255.0, 255.0, 255.0) if rng.random() < 0.8 else (30.0, 30.0, 30.0),
        stand_gap_m=u(1.0, 6.0), stand_base_m=u(0.0, 2.5),
        stand_angle=float(np.radians(u(25.0, 36.0))), stand_depth_m=u(20.0, 45.0),
        crowd_brightness=u(0.5, 1.0), seat_colour=hsv(u(0, 360), u(0.0, 0.8), u(0.15, 0.6)),
        background_colours=(hsv(u(180, 230), u(0.0, 0.4), u(0.15, 0.8)), hsv(0, 0, u(0.1, 0.35))),
        overlay=bool(rng.random() < 0.85), overlay_corner=int(rng.random() < 0.3),
        overlay_colours=(hsv(u(0, 360), u(0.3, 0.9), u(0.1, 0.4)),
                         hsv(u(0, 360), u(0.6, 1.0), u(0.6, 1.0))),
        team_codes=(TEAM_CODES[codes[0]], TEAM_CODES[codes[1]]),
        score=(int(rng.integers(0, 4)), int(rng.integers(0, 4))),
        clock=f"{int(rng.integers(0, 95)):02d}:{int(rng.integers(0, 60)):02d}",
        blur_kind=blur, blur_px=u(1.5, 5.0) if blur == "motion" else u(0.4, 1.2),
        blur_angle=u(0, np.pi),
        noise_sigma=float(rng.choice([0.0, 1.5, 3.0, 5.0], p=[0.15, 0.35, 0.35, 0.15])),
        jpeg_quality=int(rng.integers(40, 96)) if rng.random() < 0.9 else 0,
        colour_gains=tuple(float(g) for g in u(0.9, 1.1, 3)), gamma=u(0.85, 1.15),
        contrast=u(0.9, 1.15), soft_border_px=u(30.0, 50.0),
    )


def _white(rng: np.random.Generator, tint: float = 0.06) -> Colour:
    v = rng.uniform(0.9, 1.0)
    return hsv(rng.uniform(0, 360), rng.uniform(0, tint), v)


def _soccer(rng: np.random.Generator) -> dict:
    u = rng.uniform
    pattern = str(rng.choice(["none", "straight", "checker", "diagonal"], p=[0.1, 0.55, 0.25, 0.1]))
    grass = _c(rng, (80, 120), (0.5, 0.85), (0.4, 0.75))
    surround = [hsv(u(5, 20), u(0.4, 0.7), u(0.35, 0.6)),     # tartan running track
                hsv(0, 0, u(0.35, 0.6)),                      # concrete
                tuple(v * u(0.8, 0.95) for v in grass),       # grass beyond the surface
                hsv(u(200, 230), u(0.3, 0.7), u(0.25, 0.5))]  # painted margin
    roof = rng.random() < 0.4
    return dict(
        surface_kind="grass", surface_colour=grass,
        surround_colour=surround[int(rng.choice(4, p=[0.2, 0.15, 0.5, 0.15]))],
        stripe_pattern=pattern, stripe_width_m=u(4.0, 11.0), stripe_jitter=u(0.0, 0.25),
        stripe_axis=int(rng.random() < 0.3), stripe_angle=u(0.4, 1.2) * rng.choice([-1, 1]),
        stripe_contrast=u(0.05, 0.2), texture_noise=u(2.0, 6.0),
        roof_shadow=u(0.4, 0.7) if roof else 1.0,
        roof_shadow_edge=(u(0.15, 0.95), u(-0.5, 0.5), u(-10.0, 10.0) if rng.random() < 0.5 else 0.0),
        line_colours=(_white(rng),),
    )


def _volleyball(rng: np.random.Generator) -> dict:
    u = rng.uniform
    kind = "wood" if rng.random() < 0.2 else "synthetic"
    court = _c(rng, (10, 35), (0.55, 0.9), (0.55, 0.85)) if rng.random() < 0.6 else \
        _c(rng, (0, 360), (0.4, 0.9), (0.35, 0.8))
    free = _c(rng, (190, 230), (0.5, 0.9), (0.35, 0.7)) if rng.random() < 0.5 else \
        _c(rng, (90, 160), (0.4, 0.8), (0.3, 0.6))
    lines = _white(rng) if rng.random() < 0.85 else _c(rng, (40, 60), (0.6, 0.9), (0.9, 1.0))
    return dict(
        surface_kind=kind, surface_colour=free if kind == "synthetic" else _wood(rng),
        court_colour=court, surround_colour=_c(rng, (0, 360), (0.0, 0.5), (0.1, 0.35)),
        texture_noise=u(1.5, 4.0), reflection=u(0.0, 0.25), line_colours=(lines,),
        light_gradient=u(0.0, 0.12),
    )


def _wood(rng: np.random.Generator) -> Colour:
    return _c(rng, (25, 40), (0.35, 0.6), (0.6, 0.9))


def _basketball(rng: np.random.Generator) -> dict:
    u = rng.uniform
    zone = [_c(rng, (0, 360), (0.5, 0.9), (0.3, 0.7)) for _ in range(3)]
    if rng.random() < 0.5:  # three-point area just a darker stain
        zone[2] = _wood(rng)
    lines = [_white(rng), hsv(0, 0, u(0.05, 0.15)), _c(rng, (0, 360), (0.6, 1.0), (0.5, 0.9))]
    first = int(rng.choice(3, p=[0.6, 0.25, 0.15]))
    second = int(rng.integers(0, 3)) if rng.random() < 0.5 else first
    return dict(
        surface_kind="wood", surface_colour=_wood(rng),
        zone_colours=tuple(zone), surround_colour=_c(rng, (0, 360), (0.2, 0.8), (0.15, 0.5)),
        plank_width_m=u(0.05, 0.09), plank_length_m=u(1.2, 3.0), texture_noise=u(1.5, 4.0),
        reflection=u(0.05, 0.4), line_colours=(lines[first], lines[second]),
        light_gradient=u(0.0, 0.12),
    )


def _ice_hockey(rng: np.random.Generator) -> dict:
    u = rng.uniform
    return dict(
        surface_kind="ice", surface_colour=hsv(u(190, 215), u(0.02, 0.1), u(0.85, 0.97)),
        zone_colours=(hsv(u(195, 210), u(0.35, 0.6), u(0.8, 0.95)),),
        surround_colour=hsv(0, 0, u(0.1, 0.3)), texture_noise=u(1.0, 3.0),
        reflection=u(0.05, 0.3), light_blotch=u(0.0, 0.04), light_gradient=u(0.0, 0.08),
        player_shadow=u(0.7, 0.9) if rng.random() < 0.5 else 1.0,
        line_colours=(hsv(u(350, 360), u(0.75, 0.95), u(0.65, 0.85)),     # red lines
                      hsv(u(215, 230), u(0.75, 0.95), u(0.45, 0.7)),      # blue lines
                      hsv(u(45, 55), u(0.7, 0.95), u(0.8, 0.95))),        # kick plate
        line_wear=u(0.0, 0.2),
    )


def _tennis(rng: np.random.Generator) -> dict:
    u = rng.uniform
    kind = str(rng.choice(["hard", "clay"], p=[0.7, 0.3]))
    if kind == "clay":
        surface = _c(rng, (12, 25), (0.55, 0.8), (0.5, 0.75))
        court = None
        surround = hsv(u(120, 160), u(0.4, 0.7), u(0.2, 0.4))
        wear = u(0.2, 0.6)
    else:
        court = _c(rng, (200, 230), (0.4, 0.8), (0.35, 0.65)) if rng.random() < 0.7 else \
            _c(rng, (90, 150), (0.3, 0.7), (0.3, 0.6))
        surface = _c(rng, (90, 150), (0.3, 0.7), (0.25, 0.55)) if rng.random() < 0.6 else \
            _c(rng, (200, 230), (0.4, 0.8), (0.2, 0.45))
        surround = hsv(u(120, 220), u(0.3, 0.7), u(0.15, 0.35))
        wear = u(0.0, 0.2)
    return dict(
        surface_kind=kind, surface_colour=surface, court_colour=court, surround_colour=surround,
        texture_noise=u(2.0, 6.0) if kind == "clay" else u(1.0, 3.0),
        line_colours=(_white(rng),), line_wear=wear,
    )


_SURFACES = {"soccer": _soccer, "volleyball": _volleyball, "basketball": _basketball,
             "ice_hockey": _ice_hockey, "tennis": _tennis}


def _kits(rng: np.random.Generator, sport: str) -> tuple[Kit, ...]:
    names = list(KIT_COLOURS)
    a, b = rng.choice(len(names), 2, replace=False)
    if rng.random() < 0.35:  # one team in white (the hard case for line detectors)
        a = names.index("white")
        if names[b] == "white":
            b = names.index("navy")
    teams = []
    for i in (a, b):
        shirt = KIT_COLOURS[names[i]]
        shorts = KIT_COLOURS[str(rng.choice(["white", "black", "navy", names[i]]))]
        socks = KIT_COLOURS[str(rng.choice(["white", "black", names[i]]))]
        teams.append(Kit(shirt, shorts, socks))
    gk = [KIT_COLOURS[str(n)] for n in rng.choice(["green", "orange", "purple", "grey", "lime", "pink"], 2,
                                                  replace=False)]
    ref = KIT_COLOURS[str(rng.choice(REFEREE_COLOURS))]
    black = KIT_COLOURS["black"]
    return (teams[0], teams[1], Kit(gk[0], gk[0], gk[0]), Kit(gk[1], black, gk[1]), Kit(ref, black, black))
