// Numbers as the page writes them (British grouping, a dash for a missing value), and the pause
// its polls wait between requests.

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
export const fmt = (x, d = 1) => (x === null || x === undefined || !Number.isFinite(x) ? '–' : x.toLocaleString('en-GB', { minimumFractionDigits: d, maximumFractionDigits: d }));
export const whole = (x) => (Number.isFinite(x) ? Math.round(x).toLocaleString('en-GB') : '–');
