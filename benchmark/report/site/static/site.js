// slewbench site: sortable tables (click or Enter/Space on a column header's button).
// No library, no network. A cell's data-v attribute, when present, is the value it sorts by.
(function () {
  "use strict";
  function key(cell, numeric) {
    var v = cell.hasAttribute("data-v") ? cell.getAttribute("data-v") : cell.textContent.trim();
    if (!numeric) return v.toLowerCase();
    var x = parseFloat(String(v).replace(/[%+\u00a0,]/g, "").replace("\u2212", "-"));
    return isNaN(x) ? null : x;
  }
  function sortTable(table, col, th) {
    var numeric = th.getAttribute("data-type") === "num";
    var asc = th.getAttribute("aria-sort") !== "ascending";
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    var keyed = rows.map(function (row, i) { return [key(row.cells[col], numeric), i, row]; });
    keyed.sort(function (a, b) {
      var x = a[0], y = b[0];
      if (x === y) return a[1] - b[1];
      if (x === null) return 1;            // empty cells last, whatever the direction
      if (y === null) return -1;
      var c = x < y ? -1 : 1;
      return asc ? c : -c;
    });
    keyed.forEach(function (k) { body.appendChild(k[2]); });
    Array.prototype.forEach.call(table.tHead.rows[0].cells, function (h) {
      h.removeAttribute("aria-sort");
    });
    th.setAttribute("aria-sort", asc ? "ascending" : "descending");
  }
  function init() {
    var tables = document.querySelectorAll("table.sortable");
    Array.prototype.forEach.call(tables, function (table) {
      var heads = table.tHead ? table.tHead.rows[0].cells : [];
      Array.prototype.forEach.call(heads, function (th, col) {
        var button = th.querySelector("button");
        if (!button) return;
        button.addEventListener("click", function () { sortTable(table, col, th); });
      });
    });
  }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", init);
  else init();
})();
