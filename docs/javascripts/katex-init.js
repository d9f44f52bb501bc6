// Render the math of every page with the vendored KaTeX (pymdownx.arithmatex, generic mode:
// \( ... \) inline, \[ ... \] display), again after each instant-navigation page change.
function renderMath(body) {
  renderMathInElement(body, {
    delimiters: [
      { left: "\\[", right: "\\]", display: true },
      { left: "\\(", right: "\\)", display: false },
      { left: "$$", right: "$$", display: true },
    ],
    throwOnError: false,
  });
}
if (typeof document$ !== "undefined") {
  document$.subscribe(({ body }) => renderMath(body));
} else {
  document.addEventListener("DOMContentLoaded", () => renderMath(document.body));
}
