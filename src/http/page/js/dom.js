// The page's elements and styles: the helpers every part finds, builds and colours them with.

export const $ = (id) => document.getElementById(id);
export const DPR = () => window.devicePixelRatio || 1;
export const css = (name) => getComputedStyle(document.documentElement).getPropertyValue(name).trim();
// An element holding `children`: nodes, and strings or numbers as text, never parsed as
// markup (what the API or the user wrote goes into the page only so).
export const elem = (tag, ...children) => {
  const e = document.createElement(tag);
  e.append(...children);
  return e;
};
// The heading cell of a table row, and a row of a name and its value.
export const rowHead = (text) => Object.assign(elem('th', text), { scope: 'row' });
export const keyRow = ([k, v]) => elem('tr', rowHead(k), elem('td', v));
