// uPlot in a Preact component: made once, fed new data without re-creating it.
import { useEffect, useRef } from 'preact/hooks';
import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';

export interface PlotProps {
  opts: Omit<uPlot.Options, 'width' | 'height'> & { height: number };
  data: uPlot.AlignedData;
  /** Called with the plot once made (live views keep it to call setData themselves). */
  onReady?: (u: uPlot) => void;
  label: string;
}

export function Plot({ opts, data, onReady, label }: PlotProps) {
  const host = useRef<HTMLDivElement>(null);
  const plot = useRef<uPlot | null>(null);
  useEffect(() => {
    const el = host.current!;
    const width = Math.max(320, el.clientWidth || 800);
    const u = new uPlot({ ...opts, width } as uPlot.Options, data, el);
    plot.current = u;
    onReady?.(u);
    const ro = new ResizeObserver(() => {
      const w = el.clientWidth;
      if (w > 0 && Math.abs(w - u.width) > 2) u.setSize({ width: w, height: opts.height });
    });
    ro.observe(el);
    return () => {
      ro.disconnect();
      u.destroy();
      plot.current = null;
    };
    // Made once per option set; data changes go through setData below.
  }, [opts]);
  useEffect(() => {
    plot.current?.setData(data);
  }, [data]);
  return <div class="plot" ref={host} role="img" aria-label={label} />;
}
