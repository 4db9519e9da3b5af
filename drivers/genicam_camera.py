"""A camera over GenICam: harvesters (a GenTL consumer) with the vendor's GenTL producer (.cti).

Three separable pieces:
- `configure_features(node_map, settings, device)`: the node-map logic. It takes any object
  whose attributes are GenApi-like nodes (`.value`; `.min`, `.max`, `.inc` for integers and
  floats; `.symbolics` for enumerations), as harvesters' `remote_device.node_map` is. A
  feature the configuration sets and the device lacks is an error naming it; a feature the
  configuration leaves out is never written (only read, for the record).
- `grey_pixels(data, width, height, pixel_format, colour_rule, device)`: one buffer's pixels
  to greyscale with their significant bits; colour only by a configured rule.
- `GenICamCamera`: the `rotcal.machine.Camera`. It opens the producer and the device and
  configures it when made (so every configuration error comes before anything moves), and
  for each capture starts acquisition, takes the first frame within `frame_timeout_s` and
  stops again: a frame is always exposed after `capture()` was called, never a buffer left
  over from before a move. A window becomes the device's OffsetX, OffsetY, Width and Height
  (written with acquisition stopped, as GenICam requires; in its steps, the window cut out
  of what it reads: `device_span`).

Values: the pixel format and the region of interest must be taken exactly (an error
otherwise, with what the device offers); exposure and gain within the device's range are
written and read back, and the record holds both the requested and the applied value (a
device may round them to its own steps).
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from rotcal.drivers.cameras import ImageOrientation
from rotcal.machine import Frame, MachineError, Window, window_of_sensor

Pixels = npt.NDArray[np.integer[Any]]
T = TypeVar("T")

GENTL_PATH_VARIABLE = "GENICAM_GENTL64_PATH"
MAX_FRAME_TIMEOUT_S = 600.0
# significant bits of the monochrome formats; harvesters unpacks the packed ones into
# 16-bit containers, so all but Mono8 arrive as uint16 holding values up to 2**bits - 1
MONO_BITS = {
    "Mono8": 8, "Mono10": 10, "Mono10p": 10, "Mono10Packed": 10,
    "Mono12": 12, "Mono12p": 12, "Mono12Packed": 12, "Mono16": 16,
}
# 8-bit colour formats: the order of the channels in memory ("a" is alpha, never used)
COLOUR_CHANNELS = {"RGB8": "rgb", "BGR8": "bgr", "RGBa8": "rgba", "BGRa8": "bgra"}
PIXEL_FORMATS = (*MONO_BITS, *COLOUR_CHANNELS)
CHANNEL_RULES = {"red": "r", "green": "g", "blue": "b"}
COLOUR_RULES = ("luma", *CHANNEL_RULES)
# ITU-R BT.601 luma weights of R, G, B, in thousandths (0.299, 0.587, 0.114)
LUMA_WEIGHTS_PER_MILLE = {"r": 299, "g": 587, "b": 114}
_SETTING_FEATURES = {
    "pixel_format": ("PixelFormat",),
    "roi": ("OffsetX", "OffsetY", "Width", "Height"),
    "exposure_us": ("ExposureTime",),
    "gain_db": ("Gain",),
}
# harvesters logs through its own stream handler (tracebacks included); the driver reports
# every failure as a MachineError instead, so its messages go to this quiet logger
_HARVESTERS_LOG = logging.getLogger("rotcal.drivers.genicam_camera.harvesters")
_HARVESTERS_LOG.addHandler(logging.NullHandler())
_HARVESTERS_LOG.propagate = False


@dataclass(frozen=True, kw_only=True)
class GenICamSettings:
    """Which producer and device, and how to set it up. None leaves a feature as it is."""

    pixel_size_mm: float  # nominal object-side k, mm/px
    cti: Path | None = None  # the vendor's producer; None: the .cti files of GENICAM_GENTL64_PATH
    device: str | int | None = None  # id or serial number (a string), or index (an integer)
    pixel_format: str | None = None  # one of PIXEL_FORMATS
    exposure_us: float | None = None  # SFNC ExposureTime, µs
    gain_db: float | None = None  # SFNC Gain, dB
    roi: tuple[int, int, int, int] | None = None  # offset_x, offset_y, width, height, px
    colour_rule: str | None = None  # one of COLOUR_RULES; needed for a colour format only
    frame_timeout_s: float = 2.0  # bound on one capture's wait for its frame
    orientation: ImageOrientation = field(default_factory=ImageOrientation)

    def __post_init__(self) -> None:
        checks = (
            (self.pixel_size_mm > 0, f"pixel_size_mm {self.pixel_size_mm} must be positive"),
            (_names_a_device(self.device),
             f"device {self.device!r} must be an id or serial number (a string) or an index "
             "(an integer from 0)"),
            (self.pixel_format in (None, *PIXEL_FORMATS),
             f"pixel_format {self.pixel_format!r} is not one of {', '.join(PIXEL_FORMATS)}"),
            (self.exposure_us is None or (math.isfinite(self.exposure_us)
                                          and self.exposure_us > 0),
             f"exposure_us {self.exposure_us} must be a positive number of µs"),
            (self.gain_db is None or math.isfinite(self.gain_db),
             f"gain_db {self.gain_db} must be a finite number of dB"),
            (self.roi is None or _is_roi(self.roi),
             f"roi {self.roi} must be (offset_x, offset_y, width, height) in px: offsets from "
             "0, width and height from 1"),
            (self.colour_rule in (None, *COLOUR_RULES),
             f"colour_rule {self.colour_rule!r} is not one of {', '.join(COLOUR_RULES)}"),
            (0 < self.frame_timeout_s <= MAX_FRAME_TIMEOUT_S,
             f"frame_timeout_s must be above 0 and at most {MAX_FRAME_TIMEOUT_S:g} s"),
        )
        for ok, message in checks:
            if not ok:
                raise ValueError(message)


def _names_a_device(device: object) -> bool:
    if isinstance(device, bool):
        return False
    if isinstance(device, int):
        return device >= 0
    return device is None or (isinstance(device, str) and device != "")


def _is_roi(roi: Sequence[object]) -> bool:
    values = [v for v in roi if isinstance(v, int) and not isinstance(v, bool)]
    return (len(values) == len(roi) == 4 and min(values[:2]) >= 0  # offsets
            and min(values[2:]) >= 1)  # width, height


# ---- the node map ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Features:
    """The device's features after configuration, as read back from it."""

    pixel_format: str
    width: int
    height: int
    offset_x: int | None  # None: the device has no such feature
    offset_y: int | None
    exposure_us: float | None
    gain_db: float | None


def missing_features(node_map: object, settings: GenICamSettings) -> list[tuple[str, str]]:
    """(setting, feature) for every feature the settings set that the node map lacks."""
    return [(setting, feature) for setting, features in _SETTING_FEATURES.items()
            if getattr(settings, setting) is not None
            for feature in features if _node(node_map, feature) is None]


def configure_features(node_map: object, settings: GenICamSettings, device: str) -> Features:
    """Write the configured features (only those), then read them all back.

    Order: pixel format (it changes the ranges of the others), region of interest (offsets
    to their minimum first, so the width and height can reach theirs), then exposure and
    gain (their automatic control turned off first where the device has one).
    """
    missing = missing_features(node_map, settings)
    if missing:
        settings_named = sorted({setting for setting, _ in missing})
        raise MachineError(
            device, "lacks features the configuration sets: " + ", ".join(
                f"{feature} (by {setting})" for setting, feature in missing),
            hint=f"remove {' and '.join(settings_named)} from [camera.genicam] and set "
            "them with the vendor's tool if the device has them under other names",
        )
    if settings.pixel_format is not None:
        _set_enumeration(node_map, "PixelFormat", settings.pixel_format, device)
    if settings.roi is not None:
        _set_roi(node_map, settings.roi, device)
    for value, feature, auto, unit in (
        (settings.exposure_us, "ExposureTime", "ExposureAuto", "µs"),
        (settings.gain_db, "Gain", "GainAuto", "dB"),
    ):
        if value is not None:
            if _node(node_map, auto) is not None:
                _set_enumeration(node_map, auto, "Off", device)
            _set_float(node_map, feature, value, unit, device)
    return read_features(node_map, device)


def read_features(node_map: object, device: str) -> Features:
    """What the device holds now. PixelFormat, Width and Height must be there; the others
    are None where the device lacks them or cannot say."""
    return Features(
        pixel_format=str(_read(node_map, "PixelFormat", device)),
        width=int(_read(node_map, "Width", device)),
        height=int(_read(node_map, "Height", device)),
        offset_x=_optional(node_map, "OffsetX", int),
        offset_y=_optional(node_map, "OffsetY", int),
        exposure_us=_optional(node_map, "ExposureTime", float),
        gain_db=_optional(node_map, "Gain", float),
    )


def _node(node_map: object, feature: str) -> Any:
    return getattr(node_map, feature, None)


def _read(node_map: object, feature: str, device: str) -> Any:
    node = _node(node_map, feature)
    if node is None:
        raise MachineError(device, f"has no {feature} feature",
                           hint="the driver needs the SFNC features PixelFormat, Width, Height")
    try:
        return node.value
    except Exception as exc:  # GenApi's exceptions: access, not available, …
        raise MachineError(device, f"cannot read {feature}: {_reason(exc)}") from None


def _optional(node_map: object, feature: str, kind: Callable[[Any], T]) -> T | None:
    node = _node(node_map, feature)
    try:
        return None if node is None else kind(node.value)
    except Exception:  # present but not readable now: recorded as unknown, never written
        return None


def _write(node_map: object, feature: str, value: object, device: str) -> Any:
    """Write and read back."""
    node = _node(node_map, feature)
    try:
        node.value = value
        return node.value
    except Exception as exc:
        raise MachineError(device, f"refused {feature} = {value}: {_reason(exc)}",
                           hint="the device's manual, or its vendor's viewer, for what it takes "
                           "(some features can only be written while acquisition is stopped)"
                           ) from None


def _set_enumeration(node_map: object, feature: str, value: str, device: str) -> None:
    offered = _offered(node_map, feature)
    if offered is not None and value not in offered:
        raise MachineError(device, f"does not offer {feature} {value}; it offers "
                           f"{', '.join(offered)}",
                           hint="set one of those in [camera.genicam] or leave it out")
    got = _write(node_map, feature, value, device)
    if str(got) != value:
        raise MachineError(device, f"wrote {feature} = {value}, it reads back {got}")


def _offered(node_map: object, feature: str) -> tuple[str, ...] | None:
    """An enumeration's entries, where the node says (harvesters: `symbolics`)."""
    try:
        return tuple(str(s) for s in _node(node_map, feature).symbolics)
    except Exception:
        return None


def _set_roi(node_map: object, roi: tuple[int, int, int, int], device: str) -> None:
    """OffsetX, OffsetY, Width, Height: the offsets to their minimum first, so that the
    width and height can reach theirs. A device without offset features reads from its
    first column and row, and they are left alone (the configuration's roi needs them:
    `missing_features`)."""
    offset_x, offset_y, width, height = roi
    offsets = [(f, v) for f, v in (("OffsetX", offset_x), ("OffsetY", offset_y))
               if _node(node_map, f) is not None]
    for feature, _ in offsets:
        _write(node_map, feature, int(getattr(_node(node_map, feature), "min", 0)), device)
    for feature, value in (("Width", width), ("Height", height), *offsets):
        _set_integer(node_map, feature, value, device)


def _steps(node_map: object, feature: str) -> tuple[int, int]:
    """(lowest value, step) an integer feature takes: its node's min and inc (0 and 1
    where the node does not say)."""
    node = _node(node_map, feature)
    return int(getattr(node, "min", 0)), max(1, int(getattr(node, "inc", 1)))


def device_span(start: int, stop: int, frame: tuple[int, int],
                offset: tuple[int, int] | None, size: tuple[int, int]) -> tuple[int, int]:
    """(offset, size) on the device of the smallest span its steps allow that holds
    [start, stop) (device pixels), within the configured frame's span `frame` = (first,
    end). `offset`, `size`: the (lowest value, step) of the offset and size features (no
    offset feature: the span starts at the frame's first pixel). Where no such span fits
    in the frame, the frame's own: it was configured, so the device takes it."""
    first, end = frame
    if offset is None:
        begin = first
    else:
        lowest, step = offset
        begin = max(lowest + (start - lowest) // step * step, first)
    lowest, step = size
    length = max(lowest + -(-(stop - begin - lowest) // step) * step, lowest)
    if begin + length > end:
        return first, end - first
    return begin, length


def _set_integer(node_map: object, feature: str, value: int, device: str) -> None:
    node = _node(node_map, feature)
    lowest, highest = int(getattr(node, "min", value)), int(getattr(node, "max", value))
    step = max(1, int(getattr(node, "inc", 1)))
    if not lowest <= value <= highest or (value - lowest) % step:
        nearest = min(max(lowest + round((value - lowest) / step) * step, lowest),
                      lowest + (highest - lowest) // step * step)
        raise MachineError(
            device, f"cannot take {feature} {value} px: it takes {lowest} to {highest} px "
            f"in steps of {step} (now, with the other region-of-interest values)",
            hint=f"the nearest it takes is {nearest} px; set roi in [camera.genicam] so",
        )
    got = _write(node_map, feature, value, device)
    if int(got) != value:
        raise MachineError(device, f"wrote {feature} = {value} px, it reads back {got} px")


def _set_float(node_map: object, feature: str, value: float, unit: str, device: str) -> None:
    node = _node(node_map, feature)
    lowest, highest = getattr(node, "min", -math.inf), getattr(node, "max", math.inf)
    if not lowest <= value <= highest:
        raise MachineError(device, f"cannot take {feature} {value:g} {unit}: it takes "
                           f"{lowest:g} to {highest:g} {unit}",
                           hint="set a value in that range in [camera.genicam]")
    _write(node_map, feature, value, device)


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


# ---- pixels ---------------------------------------------------------------------------------


def is_colour(pixel_format: str) -> bool:
    return pixel_format in COLOUR_CHANNELS


def bit_depth(pixel_format: str) -> int:
    """Significant bits of a frame in `pixel_format` once grey (colour: 8-bit channels)."""
    return MONO_BITS.get(pixel_format, 8)


def check_pixel_format(pixel_format: str, colour_rule: str | None, device: str) -> None:
    """The driver can make grey frames of this format: a supported one, colour with a rule."""
    if pixel_format not in PIXEL_FORMATS:
        raise MachineError(
            device, f"delivers {pixel_format}, which this driver does not convert",
            hint=f"set pixel_format in [camera.genicam] to one of {', '.join(PIXEL_FORMATS)}",
        )
    if is_colour(pixel_format) and colour_rule is None:
        raise MachineError(
            device, f"delivers {pixel_format}, a colour format, and no colour_rule says how to "
            "make it grey",
            hint='set colour_rule in [camera.genicam] to "luma" (ITU-R BT.601) or to one '
            'channel ("red", "green", "blue"), or pixel_format to a Mono format',
        )


def grey_conversion(pixel_format: str, colour_rule: str | None) -> str:
    """How frames of this format become grey, in words for the run record."""
    if not is_colour(pixel_format):
        return f"none: {pixel_format} is grey, full scale {2 ** bit_depth(pixel_format) - 1}"
    if colour_rule == "luma":
        return (f"luma of {pixel_format}: (299 R + 587 G + 114 B) / 1000 (ITU-R BT.601), "
                "rounded to the nearest integer, halves up")
    return f"the {colour_rule} channel of {pixel_format}"


def grey_pixels(data: npt.NDArray[Any], width: int, height: int, pixel_format: str,
                colour_rule: str | None, device: str) -> tuple[Pixels, int]:
    """(rows × columns greyscale pixels, significant bits) of one buffer's flat pixel data."""
    check_pixel_format(pixel_format, colour_rule, device)
    channels = COLOUR_CHANNELS.get(pixel_format, "y")
    if data.size != width * height * len(channels):
        raise MachineError(device, f"delivered {data.size} values for a {width} x {height} px "
                           f"{pixel_format} frame", hint="a frame with padding or chunk data?")
    image = data.reshape(height, width, len(channels))
    if channels == "y":
        pixels = image[:, :, 0]
        full_scale = 2 ** bit_depth(pixel_format) - 1
        top = int(pixels.max())
        if top > full_scale:
            raise MachineError(device, f"delivered a pixel value {top} above {pixel_format}'s "
                               f"full scale {full_scale}",
                               hint="the device's PixelFormat against the data it sends")
        return np.ascontiguousarray(pixels), bit_depth(pixel_format)
    assert colour_rule is not None  # check_pixel_format
    if colour_rule in CHANNEL_RULES:
        return np.ascontiguousarray(image[:, :, channels.index(CHANNEL_RULES[colour_rule])]), 8
    weighted = np.zeros((height, width), dtype=np.uint32)
    for channel, weight in LUMA_WEIGHTS_PER_MILLE.items():
        weighted += weight * image[:, :, channels.index(channel)].astype(np.uint32)
    return ((weighted + 500) // 1000).astype(np.uint8), 8


# ---- producers and devices ------------------------------------------------------------------


def producer_files(cti: Path | None) -> list[Path]:
    """The GenTL producers to load: `cti`, or the .cti files in GENICAM_GENTL64_PATH's folders."""
    if cti is not None:
        if not cti.is_file():
            raise MachineError(f"GenICam producer {cti}", "is not a file",
                               hint="give the path of the vendor's GenTL producer (.cti)")
        return [cti]
    folders = [Path(p) for p in os.environ.get(GENTL_PATH_VARIABLE, "").split(os.pathsep) if p]
    found = sorted({p for folder in folders if folder.is_dir() for p in folder.glob("*.cti")})
    if not found:
        where = (f"{GENTL_PATH_VARIABLE} ({os.pathsep.join(map(str, folders))}) holds none"
                 if folders else f"{GENTL_PATH_VARIABLE} is not set")
        raise MachineError("GenICam camera", f"no GenTL producer (.cti) to load: {where}",
                           hint="give the vendor's .cti file (cti in [camera.genicam]; --cti "
                           f"of rotcal camera list), or set {GENTL_PATH_VARIABLE} to the folder "
                           "holding it")
    return found


@dataclass(frozen=True)
class DeviceEntry:
    """One device a producer offers, as its device information says ("" where it cannot)."""

    index: int
    id: str
    serial: str
    model: str
    vendor: str

    def line(self) -> str:
        return f"{self.index}: id {self.id!r}, serial {self.serial!r}, {self.vendor} {self.model}"


def device_entries(harvester: Any) -> list[DeviceEntry]:
    return [DeviceEntry(i, _info(d, "id_"), _info(d, "serial_number"), _info(d, "model"),
                        _info(d, "vendor")) for i, d in enumerate(harvester.device_info_list)]


def _info(device_info: Any, name: str) -> str:
    try:
        return str(getattr(device_info, name))
    except Exception:  # GenTL: "not available" for what a producer does not report
        return ""


def choose_device(entries: Sequence[DeviceEntry], wanted: str | int | None,
                  producers: str) -> DeviceEntry:
    """The device named by index, id or serial number (an id first); with none named, the
    only one there is."""
    if isinstance(wanted, int):
        chosen = [e for e in entries if e.index == wanted]
    elif isinstance(wanted, str):
        chosen = [e for e in entries if e.id == wanted] or [e for e in entries
                                                           if e.serial == wanted]
    else:
        chosen = list(entries)
    if len(chosen) == 1:
        return chosen[0]
    found = "; ".join(e.line() for e in entries) if entries else "none"
    if wanted is None and entries:
        problem, hint = (f"{len(entries)} devices found and none chosen",
                         "set device in [camera.genicam] to an id, a serial number or an index")
    elif len(chosen) > 1:
        problem, hint = (f"{len(chosen)} devices have serial number {wanted!r}",
                         "choose the device by its id or index")
    else:
        problem, hint = (f"no device {wanted!r}" if wanted is not None else "no device found",
                         "check device in [camera.genicam], the cable and power, and that the "
                         ".cti is the camera vendor's producer")
    raise MachineError(f"GenICam camera ({producers})", f"{problem}; devices found: {found}",
                       hint=hint)


def _harvesters_core() -> Any:
    try:
        from harvesters import core
    except ImportError:
        raise MachineError("GenICam camera", "the harvesters package is not installed",
                           hint="pip install 'rotcal[genicam]'") from None
    return core


def new_harvester(producers: Sequence[Path]) -> Any:
    """A harvester with the producers loaded and its device list read."""
    harvester = _harvesters_core().Harvester(logger=_HARVESTERS_LOG)
    try:
        load_producers(harvester, producers)
    except MachineError:
        harvester.reset()
        raise
    return harvester


def load_producers(harvester: Any, producers: Sequence[Path]) -> None:
    try:
        for path in producers:
            harvester.add_file(str(path))
        harvester.update()
    except Exception as exc:
        raise MachineError(f"GenICam producer {', '.join(map(str, producers))}",
                           f"cannot be loaded: {_reason(exc)}",
                           hint="is it the vendor's 64-bit GenTL producer (.cti)?") from None


def list_devices(cti: Path | None) -> tuple[list[Path], list[DeviceEntry]]:
    """(producers loaded, the devices they offer): for `rotcal camera list`."""
    producers = producer_files(cti)
    harvester = new_harvester(producers)
    try:
        return producers, device_entries(harvester)
    finally:
        harvester.reset()


# ---- the camera -----------------------------------------------------------------------------


class GenICamCamera:
    """A GenICam camera through harvesters. Implements `rotcal.machine.Camera`.

    `harvester`: a harvesters `Harvester` to use instead of a new one (tests reset it to make
    the device disappear); the camera loads the producers into it and resets it on close.
    """

    def __init__(self, settings: GenICamSettings, *, harvester: Any | None = None) -> None:
        self.settings = settings
        self.orientation = settings.orientation
        self.producers = producer_files(settings.cti)
        self.device = f"GenICam camera ({', '.join(p.name for p in self.producers)})"
        self._acquirer: Any = None
        self._harvester = harvester or new_harvester(self.producers)
        try:
            if harvester is not None:
                load_producers(harvester, self.producers)
            self.entry = choose_device(device_entries(self._harvester), settings.device,
                                       ", ".join(map(str, self.producers)))
            self.device = f"GenICam camera {self.entry.id or self.entry.index}"
            self._acquirer = self._open(self.entry)
            self.features = configure_features(self._acquirer.remote_device.node_map,
                                               settings, self.device)
            check_pixel_format(self.features.pixel_format, settings.colour_rule, self.device)
        except BaseException:
            self.close()
            raise
        self.bit_depth = bit_depth(self.features.pixel_format)
        self._shape = self.orientation.shape((self.features.height, self.features.width))
        # (offset x, offset y, width, height) in the device's pixels: the configured frame,
        # and what the device is set to read now (None: unknown, after a failed write)
        self._frame_roi = (self.features.offset_x or 0, self.features.offset_y or 0,
                           self.features.width, self.features.height)
        self._device_roi: tuple[int, int, int, int] | None = self._frame_roi

    def _open(self, entry: DeviceEntry) -> Any:
        try:
            return self._harvester.create(entry.index)
        except Exception as exc:
            raise MachineError(self.device, f"cannot open: {_reason(exc)}",
                               hint="is another program (the vendor's viewer) using it?"
                               ) from None

    @property
    def shape(self) -> tuple[int, int]:
        return self._shape

    @property
    def pixel_size_mm(self) -> float:
        return self.settings.pixel_size_mm

    def capture(self, window: Window | None = None) -> Frame:
        """A frame of the configured frame, or of `window` of it: the device reads the
        window (its raw pixels, turned as the frame is), or the least its steps allow about
        it, and the window is cut out of that."""
        raw = self.orientation.raw_window(window_of_sensor(window, self._shape, self.device))
        roi = self._roi_about(raw)
        self._read_roi(roi)
        width, height, pixel_format, data = self._grab()
        if (width, height) != roi[2:] or pixel_format != self.features.pixel_format:
            raise MachineError(
                self.device, f"delivered a {width} x {height} px {pixel_format} frame, "
                f"set to {roi[2]} x {roi[3]} px {self.features.pixel_format}",
                hint="was the camera changed by another program during the run?",
            )
        pixels, depth = grey_pixels(data, width, height, pixel_format,
                                    self.settings.colour_rule, self.device)
        u0, v0 = self._frame_roi[0] + raw.u0 - roi[0], self._frame_roi[1] + raw.v0 - roi[1]
        pixels = pixels[v0:v0 + raw.height, u0:u0 + raw.width]
        return Frame(pixels=self.orientation.apply(pixels), bit_depth=depth, window=window)

    def _roi_about(self, raw: Window) -> tuple[int, int, int, int]:
        """The device's (offset x, offset y, width, height) to read the raw window `raw`
        of the configured frame: the least its features' steps allow about it."""
        node_map = self._open_acquirer().remote_device.node_map
        fx, fy, fw, fh = self._frame_roi
        spans = [device_span(start, stop, (first, first + size),
                             _steps(node_map, offset) if _node(node_map, offset) is not None
                             else None,
                             _steps(node_map, extent))
                 for start, stop, first, size, offset, extent in (
                     (fx + raw.u0, fx + raw.u1, fx, fw, "OffsetX", "Width"),
                     (fy + raw.v0, fy + raw.v1, fy, fh, "OffsetY", "Height"))]
        (x, width), (y, height) = spans
        return x, y, width, height

    def _read_roi(self, roi: tuple[int, int, int, int]) -> None:
        """Set the device to read `roi`, if it does not already. GenICam locks these
        features while a stream runs (TLParamsLocked); acquisition runs only inside
        `_grab`, so they are always written with it stopped."""
        if roi != self._device_roi:
            self._device_roi = None  # unknown until every feature is written
            _set_roi(self._open_acquirer().remote_device.node_map, roi, self.device)
            self._device_roi = roi

    def _open_acquirer(self) -> Any:
        """The device's image acquirer; MachineError when it is no longer open."""
        acquirer = self._acquirer
        if acquirer is None or not acquirer.is_valid():
            raise MachineError(self.device, "is no longer open: its producer was reset, the "
                               "device was disconnected, or the camera was closed",
                               hint="check the cable and power, then run again")
        return acquirer

    def _grab(self) -> tuple[int, int, str, npt.NDArray[Any]]:
        """Start, fetch the first frame within the bound, stop: (width, height, format, data)."""
        acquirer = self._open_acquirer()
        timeout_s = self.settings.frame_timeout_s
        try:
            acquirer.start()
            with acquirer.fetch(timeout=timeout_s) as buffer:
                component = buffer.payload.components[0]
                # the data are a view of the producer's buffer, which is queued again on exit
                grabbed = (int(component.width), int(component.height),
                           str(component.data_format), np.array(component.data, copy=True))
        except _harvesters_core().TimeoutException:
            self._stop_after_failure()
            raise MachineError(
                self.device, f"delivered no frame within {timeout_s:g} s (frame_timeout_s)",
                hint="the device must run free (TriggerMode Off); check exposure and frame "
                "rate against the bound, the cable and the link's bandwidth",
            ) from None
        except Exception as exc:
            self._stop_after_failure()
            raise MachineError(self.device, f"failed to deliver a frame: {_reason(exc)}",
                               hint="check the cable and power; was the device unplugged?"
                               ) from None
        try:
            acquirer.stop()
        except Exception as exc:
            raise MachineError(self.device, f"failed to stop acquisition: {_reason(exc)}"
                               ) from None
        return grabbed

    def _stop_after_failure(self) -> None:
        try:
            self._acquirer.stop()
        except Exception:  # best effort: the failure that brought us here is the one reported
            _HARVESTERS_LOG.debug("stop after a failed capture failed", exc_info=True)

    def close(self) -> None:
        """Stop acquisition and release the device and producers (idempotent; never raises)."""
        self._acquirer = None
        try:
            self._harvester.reset()  # destroys its acquirers (stopping them) and producers
        except Exception:
            _HARVESTERS_LOG.debug("reset on close failed", exc_info=True)

    def describe(self) -> dict[str, Any]:
        f, s = self.features, self.settings
        converted = is_colour(f.pixel_format)
        return {
            "driver": "genicam",
            "cti": [str(p) for p in self.producers],
            "device": {"id": self.entry.id, "serial": self.entry.serial,
                       "model": self.entry.model, "vendor": self.entry.vendor,
                       "index": self.entry.index},
            "device_setting": s.device,
            "pixel_format": f.pixel_format,
            "bit_depth": self.bit_depth,
            "full_scale": 2 ** self.bit_depth - 1,
            "colour_rule": s.colour_rule if converted else None,
            "grey_conversion": grey_conversion(f.pixel_format, s.colour_rule),
            "exposure_us": f.exposure_us,
            "exposure_us_requested": s.exposure_us,
            "gain_db": f.gain_db,
            "gain_db_requested": s.gain_db,
            "roi": [f.offset_x, f.offset_y, f.width, f.height],
            "frame_timeout_s": s.frame_timeout_s,
            "pixel_size_mm": s.pixel_size_mm,
            "u_axis": self.orientation.u_axis,
            "v_axis": self.orientation.v_axis,
        }
