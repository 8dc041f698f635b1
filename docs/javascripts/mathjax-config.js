// MathJax 3, served from the site (no network): pymdownx.arithmatex's generic output
window.MathJax = {
  tex: { inlineMath: [["\\(", "\\)"]], displayMath: [["\\[", "\\]"]],
         processEscapes: true, processEnvironments: true },
  options: { ignoreHtmlClass: ".*|", processHtmlClass: "arithmatex" },
  chtml: { fontURL: new URL("mathjax/output/chtml/fonts/woff-v2",
                            document.currentScript.src).href }
};
document$.subscribe(() => { if (MathJax.typesetPromise) { MathJax.typesetPromise(); } });
