"""The page around the sections: style, the self-check script and its Content-Security-Policy.

The policy lets the page load nothing but its own data: URIs, inline style and the one
self-check script (allowed by its hash), so even a browser asked to fetch something would
refuse. The script counts images that failed to decode, resources fetched and policy
violations, and writes them into `#selfcheck` (tests read it from Chromium's DOM).
"""

from __future__ import annotations

import base64
import hashlib

from rotcal.report.markup import esc

SELF_CHECK_JS = """\
var rotcalViolations = 0;
document.addEventListener('securitypolicyviolation', function () { rotcalViolations += 1; });
window.addEventListener('load', function () {
  var images = document.images, broken = 0;
  for (var i = 0; i < images.length; i++) {
    if (!images[i].complete || images[i].naturalWidth === 0) { broken += 1; }
  }
  var result = {images: images.length, broken: broken,
                svgs: document.querySelectorAll('svg').length,
                requests: performance.getEntriesByType('resource').length,
                violations: rotcalViolations};
  var out = document.getElementById('selfcheck');
  out.setAttribute('data-result', JSON.stringify(result));
  out.textContent = 'Self-check in this browser: ' + images.length + ' images, ' +
    (broken === 0 ? 'all decoded' : broken + ' failed to decode') + '; ' +
    result.requests + ' network requests.';
});
"""

CSS = """\
:root { --ok: #1f7a3a; --bad: #b3261e; --warn: #b25e00; --ink: #1d2330; --muted: #677085;
        --line: #dde1e8; --soft: #f5f6f9; --accent: #2456a6; }
* { box-sizing: border-box; }
body { margin: 0; font: 15px/1.45 system-ui, -apple-system, "Segoe UI", sans-serif;
       color: var(--ink); background: #fff; }
main { max-width: 1180px; margin: 0 auto; padding: 0 28px 40px; }
header { margin: 0 -28px; padding: 22px 28px 18px; color: #fff; background: var(--muted); }
header.passed { background: var(--ok); } header.failed { background: var(--warn); }
header.aborted { background: var(--bad); }
header h1 { margin: 2px 0 0; font-size: 30px; font-weight: 650; letter-spacing: .2px; }
header .status { font-size: 13px; font-weight: 700; letter-spacing: 2px; opacity: .92; }
header .explain { margin: 4px 0 0; font-size: 16px; opacity: .95; }
nav { position: sticky; top: 0; z-index: 2; margin: 0 -28px; padding: 8px 28px;
      background: #ffffffee; border-bottom: 1px solid var(--line); font-size: 14px; }
nav a { margin-right: 16px; color: var(--accent); text-decoration: none; }
h2 { margin: 30px 0 10px; font-size: 20px; border-bottom: 2px solid var(--line);
     padding-bottom: 4px; }
h3 { margin: 18px 0 8px; font-size: 16px; }
dl { display: grid; grid-template-columns: max-content 1fr; gap: 4px 18px; margin: 14px 0; }
dt { color: var(--muted); } dd { margin: 0; }
table { border-collapse: collapse; margin: 6px 0 10px; font-size: 14px; }
th { text-align: left; font-weight: 600; color: var(--muted); border-bottom: 2px solid var(--line);
     padding: 5px 12px 5px 0; }
td { border-bottom: 1px solid var(--line); padding: 5px 12px 5px 0; vertical-align: top; }
table.inner td, table.inner th { border: 0; padding: 0 10px 0 0; }
table.values td:nth-child(2) { text-align: right; }
.num { font-variant-numeric: tabular-nums; white-space: nowrap; }
.unit { color: var(--muted); }
.muted { color: var(--muted); }
code { font: 13px ui-monospace, "DejaVu Sans Mono", monospace; }
tr.fail td { background: #fbeceb; }
.badge { display: inline-block; padding: 0 8px; border-radius: 9px; font-size: 12px;
         font-weight: 700; letter-spacing: .5px; color: #fff; }
.badge.pass { background: var(--ok); } .badge.fail { background: var(--bad); }
.badge.unproven { background: var(--warn); }
.error { border-left: 6px solid var(--bad); background: #fbeceb; padding: 4px 18px 10px;
         margin-top: 18px; }
.error h2 { border: 0; margin-top: 10px; color: var(--bad); }
.error .message { font-size: 17px; font-weight: 600; }
pre.quote { background: #fff; padding: 8px 10px; border: 1px solid #efc7c4; overflow-x: auto; }
pre.quote .err { font-weight: 700; color: var(--bad); } pre.quote .ctx { color: var(--muted); }
.note { color: var(--warn); }
.note.warn { border-left: 6px solid var(--warn); background: #fdf3e6; padding: 8px 14px; }
figure { margin: 12px 0 22px; }
figcaption { font-size: 13.5px; color: #3b4254; max-width: 1000px; margin-top: 4px; }
.figures { display: flex; flex-wrap: wrap; gap: 8px 26px; }
.figures figure { width: 470px; }
.thumbs figure { width: 250px; margin: 0; }
svg.plot { background: #fff; max-width: 100%; height: auto; }
svg .grid { stroke: #eceef3; stroke-width: 1; }
svg .frame { fill: none; stroke: #9aa1b1; stroke-width: 1; }
svg .label { fill: #3b4254; } svg text { fill: #3b4254; }
svg .muted { fill: var(--muted); }
svg .sample { fill: var(--accent); }
svg .peak { stroke: var(--bad); stroke-width: 2; }
svg .peak-label { fill: var(--bad); }
svg .range { stroke: #9aa1b1; stroke-dasharray: 4 3; }
svg .zone { fill: #dff0e3; stroke: #8cc79b; }
svg .baseline { stroke: #c5cad5; } svg .tick { stroke: #9aa1b1; }
svg .nominal { stroke: var(--ink); stroke-width: 1.5; }
svg .dot.pass { fill: var(--ok); } svg .dot.fail { fill: var(--bad); }
svg .dot.unproven { fill: var(--warn); }
svg .guard { stroke-width: 3; } svg .guard.pass { stroke: var(--ok); }
svg .guard.fail { stroke: var(--bad); } svg .guard.unproven { stroke: var(--warn); }
svg .dev.pass { fill: var(--ok); font-weight: 600; }
svg .dev.fail { fill: var(--bad); font-weight: 700; }
svg .dev.unproven { fill: var(--warn); font-weight: 700; }
svg .mean { stroke: var(--accent); stroke-dasharray: 6 4; } svg .mean-label { fill: var(--accent); }
svg .check-name { font-weight: 600; fill: var(--ink); }
svg .lane { stroke: #eceef3; }
svg .fitted { fill: none; stroke: var(--bad); stroke-width: 1.5; }
svg .centre-mark { stroke: var(--bad); } svg .stem { stroke: var(--accent); }
figure .pair { display: flex; gap: 14px; align-items: flex-start; flex-wrap: wrap; }
svg .ev { fill: #7d8699; } svg .ev.capture { fill: #b9c6e4; } svg .ev.saved { fill: var(--accent); }
svg .ev.focus { fill: #7b4fb4; } svg .ev.edge { fill: #0f8a8a; } svg .ev.check { fill: var(--ok); }
svg .ev.failed, svg .ev.abort, svg .ev.internal_error { fill: var(--bad); }
figure.edge .pair { display: flex; gap: 14px; align-items: flex-start; }
figure.edge dl { margin: 0; font-size: 13.5px; gap: 2px 12px; align-content: start; }
.overlay { position: relative; flex: none; border: 1px solid var(--line); }
.overlay img { display: block; }
.overlay svg { position: absolute; left: 0; top: 0; }
.pixelated img { image-rendering: pixelated; }
.overlay .fit { stroke: #ff2d2d; stroke-width: 1.6; }
.overlay .pt { fill: #39d353; }
.overlay .zoombox { fill: none; stroke: #ffd400; stroke-width: 1.5; }
.overlay .centre { fill: none; stroke: #3da5ff; stroke-width: 1.2; }
.noimage { width: 360px; height: 120px; display: flex; align-items: center;
           justify-content: center; background: var(--soft); color: var(--muted); }
.bar { display: inline-block; width: 90px; height: 9px; background: var(--soft);
       vertical-align: middle; }
.bar span { display: block; height: 100%; background: var(--accent); }
details { margin: 8px 0; } summary { cursor: pointer; }
pre.listing { font: 12.5px/1.5 ui-monospace, "DejaVu Sans Mono", monospace; background: var(--soft);
              padding: 8px 0; overflow-x: auto; counter-reset: none; }
pre.listing > span { display: block; padding-right: 12px; }
pre.listing .ln { display: inline-block; width: 4em; padding-right: 8px; text-align: right;
                  color: #9aa1b1; user-select: none; }
pre.listing .mk { display: inline-block; width: 1.6em; color: var(--muted); }
pre.listing .err { background: #f8d3d0; font-weight: 700; }
pre.listing .err .mk { color: var(--bad); }
pre.listing .chk-pass .mk { color: var(--ok); } pre.listing .chk-fail .mk { color: var(--bad); }
pre.listing :target { outline: 2px solid var(--accent); }
footer { margin-top: 30px; font-size: 12.5px; color: var(--muted); }
@media print { nav { display: none; } header { print-color-adjust: exact; } }
"""


def script_hash(script: str) -> str:
    digest = hashlib.sha256(script.encode("utf-8")).digest()
    return "sha256-" + base64.b64encode(digest).decode("ascii")


CSP = (f"default-src 'none'; img-src data:; style-src 'unsafe-inline'; "
       f"script-src '{script_hash(SELF_CHECK_JS)}'; base-uri 'none'; form-action 'none'")


def document(title: str, header: str, nav: list[tuple[str, str]], body: str,
             footer: str) -> str:
    """The whole page: `header` (ready HTML) above a sticky navigation bar, then `body`."""
    links = "".join(f"<a href=\"#{esc(anchor)}\">{esc(label)}</a>" for anchor, label in nav)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta http-equiv=\"Content-Security-Policy\" content=\"{esc(CSP)}\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{esc(title)}</title><style>{CSS}</style>"
            f"<script>{SELF_CHECK_JS}</script></head><body><main>{header}"
            f"<nav>{links}</nav>{body}"
            f"<footer>{footer}<p id=\"selfcheck\"></p></footer></main></body></html>\n")
