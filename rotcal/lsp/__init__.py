"""The editor layer: `rotcal lsp`, a language server (pygls, the `lsp` extra).

It sits beside the CLI and uses text → syntax → loader → checker, nothing below:
`analysis.py` holds what a document says (diagnostics, names, places, types), pure of the
protocol; `server.py` answers the editor through pygls; `words.py` the short docs shown on
hover (docs/language.md has each at length).
"""
