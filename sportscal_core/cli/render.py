"""``sportscal render``: edge image, or template overlay on a frame, of a camera or homography."""
from __future__ import annotations

import argparse

from ..engine import render_edges
from ..fields import available_sports, load_template
from ..overlay import draw_overlay
from .inputs import parse_camera, parse_homography, parse_size, read_image, write_image


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("render", help="draw the field template for a camera or homography",
                       description="Render the field markings seen by a camera (white on black),"
                                   " or draw them over --image.")
    p.add_argument("output", help="output image (.png, .jpg)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--camera", help="camera JSON (file or inline): focal_length_px, pan_deg,"
                                      " tilt_deg, center_m[, roll_deg]")
    src.add_argument("--homography", help="homography JSON (file or inline): 3x3 field->image,"
                                          " or an object with homography_field_to_image or "
                                          "homography_template_yd_to_image_px")
    p.add_argument("--frame", help="frame key when the homography file holds several")
    p.add_argument("--image", help="frame to draw on (else a black edge image)")
    p.add_argument("--sport", default="soccer", choices=available_sports())
    p.add_argument("--size", default="1280x720", help="edge image size WxH without --image")
    p.add_argument("--line-width", type=float, default=2.0, help="line width, px")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    image = read_image(args.image) if args.image else None
    size = (image.shape[1], image.shape[0]) if image is not None else parse_size(args.size)
    h = (parse_camera(args.camera, size).homography if args.camera
         else parse_homography(args.homography, args.frame))
    template = load_template(args.sport)
    out = (draw_overlay(image, h, template, line_width_px=args.line_width) if image is not None
           else render_edges(h, template, size, line_width_px=args.line_width))
    write_image(args.output, out)
    print(f"wrote {args.output} ({size[0]}x{size[1]})")
    return 0
