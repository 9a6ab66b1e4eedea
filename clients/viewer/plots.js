// The plots beside the 3D view, drawn as inline SVG: joint positions and velocities against
// their limits, mesh clearance over time with its target, and the tool-centre paths from above.
// Each data series is one <polyline class="series"> with one point per datum, so a test can count
// them; every time plot has a cursor line that follows the slider.

const SVG = "http://www.w3.org/2000/svg";
export const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"];

function element(name, attributes = {}, parent = null) {
  const node = document.createElementNS(SVG, name);
  for (const [key, value] of Object.entries(attributes)) node.setAttribute(key, value);
  if (parent) parent.appendChild(node);
  return node;
}

function fixed(x) {
  return Number.isFinite(x) ? x.toFixed(2) : "0";
}

// A data box on a pixel box (y up in data, down in SVG).
function axes(width, height, pad, xmin, xmax, ymin, ymax) {
  if (!(xmax > xmin)) xmax = xmin + 1;
  if (!(ymax > ymin)) {
    ymin -= 0.5;
    ymax += 0.5;
  }
  const margin = 0.06 * (ymax - ymin);
  ymin -= margin;
  ymax += margin;
  return {
    width, height, pad, xmin, xmax, ymin, ymax,
    px: (x) => pad.left + ((x - xmin) / (xmax - xmin)) * (width - pad.left - pad.right),
    py: (y) => pad.top + (1 - (y - ymin) / (ymax - ymin)) * (height - pad.top - pad.bottom),
  };
}

function svgBox(parent, width, height, title) {
  const svg = element("svg", { class: "plot", viewBox: `0 0 ${width} ${height}` }, parent);
  element("title", {}, svg).textContent = title;
  return svg;
}

function polyline(svg, a, xs, ys, color, extra = {}) {
  const points = xs.map((x, i) => {
    const y = Math.min(Math.max(ys[i], a.ymin), a.ymax);
    return `${fixed(a.px(x))},${fixed(a.py(y))}`;
  });
  return element("polyline", {
    class: "series", fill: "none", stroke: color, "stroke-width": 1.3,
    points: points.join(" "), ...extra,
  }, svg);
}

function dashedAt(svg, a, y, color) {
  element("line", {
    class: "limit", x1: a.px(a.xmin), x2: a.px(a.xmax), y1: a.py(y), y2: a.py(y),
    stroke: color, "stroke-dasharray": "4 3",
  }, svg);
}

function cursor(svg, a) {
  const line = element("line", {
    class: "cursor", x1: a.px(a.xmin), x2: a.px(a.xmin), y1: a.pad.top,
    y2: a.height - a.pad.bottom,
  }, svg);
  return (t) => {
    const x = fixed(a.px(t));
    line.setAttribute("x1", x);
    line.setAttribute("x2", x);
  };
}

/**
 * One small panel per joint: values[j][k] at times[k], the joint's [lower[j], upper[j]] dashed.
 * Returns setCursor(t).
 */
export function jointPanels(container, { times, values, lower, upper, names }) {
  container.replaceChildren();
  const cursors = [];
  const duration = times[times.length - 1];
  names.forEach((name, j) => {
    const svg = svgBox(container, 160, 70, name);
    const a = axes(160, 70, { left: 4, right: 4, top: 12, bottom: 4 }, 0, duration,
                   lower[j], upper[j]);
    element("rect", { x: 0.5, y: 0.5, width: 159, height: 69, fill: "none", stroke: "#ddd" }, svg);
    element("text", { x: 4, y: 9 }, svg).textContent = name.replace(/_joint/, "");
    dashedAt(svg, a, lower[j], "#d62728");
    dashedAt(svg, a, upper[j], "#d62728");
    polyline(svg, a, times, values[j], "#1f77b4", { "data-joint": name });
    cursors.push(cursor(svg, a));
  });
  return (t) => cursors.forEach((set) => set(t));
}

/**
 * Obstacle and self clearance over time with the target dashed; `series` is
 * [{name, color, times, values}]. Returns setCursor(t).
 */
export function clearancePlot(container, { duration, series, target_m }) {
  container.replaceChildren();
  const width = 480, height = 140;
  let highest = target_m;
  for (const s of series) for (const v of s.values) highest = Math.max(highest, v);
  const a = axes(width, height, { left: 34, right: 8, top: 8, bottom: 18 }, 0, duration, 0,
                 Math.min(highest, 1.0));
  const svg = svgBox(container, width, height, "clearance");
  element("rect", {
    x: a.pad.left, y: a.pad.top, width: width - a.pad.left - a.pad.right,
    height: height - a.pad.top - a.pad.bottom, fill: "none", stroke: "#ccc",
  }, svg);
  for (const value of [0, target_m, a.ymax]) {
    element("text", { x: a.pad.left - 3, y: a.py(value) + 3, "text-anchor": "end" }, svg)
      .textContent = value.toFixed(2);
  }
  element("text", { x: width - a.pad.right, y: height - 5, "text-anchor": "end" }, svg)
    .textContent = `${duration.toFixed(2)} s`;
  dashedAt(svg, a, target_m, "#d62728");
  for (const s of series) {
    polyline(svg, a, s.times, s.values, s.color, { "data-series": s.name });
  }
  return cursor(svg, a);
}

/** Each tool's path seen from above, equal scales; `paths` is [{name, points: [[x, y]]}]. */
export function toolPaths(container, { paths }) {
  container.replaceChildren();
  const xs = paths.flatMap((p) => p.points.map((q) => q[0]));
  const ys = paths.flatMap((p) => p.points.map((q) => q[1]));
  const x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
  // Equal scales on x and y, a margin of 5 % of the larger span around the paths.
  const pad = 0.05 * Math.max(x1 - x0, y1 - y0, 0.1);
  const xspan = x1 - x0 + 2 * pad, yspan = y1 - y0 + 2 * pad;
  const width = 480;
  const scale = Math.min((width - 20) / xspan, 150 / yspan);
  const height = yspan * scale + 30;
  const px = (x) => 10 + (x - x0 + pad) * scale;
  const py = (y) => height - 20 - (y - y0 + pad) * scale;
  const svg = svgBox(container, width, height, "tool paths");
  const dots = [];
  paths.forEach((path, k) => {
    const color = COLORS[k % COLORS.length];
    element("polyline", {
      class: "series", fill: "none", stroke: color, "stroke-width": 1.5, "data-tool": path.name,
      points: path.points.map((q) => `${fixed(px(q[0]))},${fixed(py(q[1]))}`).join(" "),
    }, svg);
    // The style attribute: the stylesheet's text fill would override a fill attribute.
    element("text", { x: 10 + 150 * k, y: height - 5, style: `fill: ${color}` }, svg).textContent =
      path.name;
    dots.push(element("circle", { r: 3.5, fill: color, stroke: "#000" }, svg));
  });
  return (index) => {
    paths.forEach((path, k) => {
      const q = path.points[Math.min(index, path.points.length - 1)];
      dots[k].setAttribute("cx", fixed(px(q[0])));
      dots[k].setAttribute("cy", fixed(py(q[1])));
    });
  };
}

/** Point counts of every series polyline under `root`, by its data-* name. */
export function pointCounts(root) {
  const counts = {};
  for (const line of root.querySelectorAll("polyline.series")) {
    const name = line.dataset.joint || line.dataset.series || line.dataset.tool;
    const text = line.getAttribute("points").trim();
    counts[name] = text ? text.split(/\s+/).length : 0;
  }
  return counts;
}
