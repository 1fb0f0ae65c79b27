// Line plots of series over the model history, drawn by uPlot (vendor/uplot, loaded as a
// classic script before the page's modules, so it is the global uPlot here).

const kColors = [
  "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
  "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f",
];

export class SeriesPlot {
  // container: an empty element the plot fills (its width); xLabel, yLabel: axis titles.
  constructor(container, { xLabel, yLabel, height = 260 }) {
    this.container = container;
    this.xLabel = xLabel;
    this.yLabel = yLabel;
    this.height = height;
    this.plot = null;
    this.labels = null;
    this.updates = 0;
    if (typeof ResizeObserver === "function") {
      this.resize = new ResizeObserver(() => {
        if (this.plot) this.plot.setSize({ width: this.width(), height: this.height });
      });
      this.resize.observe(container);
    }
  }

  width() {
    return Math.max(320, this.container.clientWidth || 640);
  }

  // {x: [...], series: [{label, values}], versions: [...]}. The plot is made again when the
  // set of series changes (a new term entered the model), else only its data is replaced.
  update({ x, series, versions }) {
    const labels = series.map((s) => s.label).join("\n");
    const data = [x, ...series.map((s) => s.values)];
    if (!this.plot || labels !== this.labels) {
      if (this.plot) this.plot.destroy();
      this.labels = labels;
      this.plot = new globalThis.uPlot(this.options(series), data, this.container);
    } else {
      this.plot.setData(data);
    }
    this.updates += 1;
    // For whoever reads the page (people, and the browser test): what is drawn.
    const d = this.container.dataset;
    d.points = String(x.length);
    d.series = String(series.length);
    d.version = String(versions.length ? versions[versions.length - 1] : 0);
    d.updates = String(this.updates);
  }

  options(series) {
    return {
      width: this.width(),
      height: this.height,
      scales: { x: { time: false } },
      axes: [
        { label: this.xLabel, stroke: "#444", grid: { stroke: "#eee" } },
        { label: this.yLabel, stroke: "#444", grid: { stroke: "#eee" }, size: 64 },
      ],
      // Labels only: values under the cursor would need a hover a screenshot cannot show.
      legend: { live: false },
      series: [
        { label: this.xLabel },
        ...series.map((s, i) => ({
          label: s.label,
          stroke: kColors[i % kColors.length],
          width: 2,
          points: { show: false },
          spanGaps: false,
        })),
      ],
    };
  }
}
