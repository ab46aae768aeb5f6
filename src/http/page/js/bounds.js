// The bounds a job may put on each design parameter: a row of inputs a parameter.

import { $, elem, rowHead } from './dom.js';

export const PARAMS = [
  ['b', 'b, mm'], ['h', 'h, mm'], ['theta1', 'θ1, °'], ['theta2', 'θ2, °'], ['theta3', 'θ3, °'],
  ['theta_v', 'θv, °'], ['x_v', 'x_v, mm'], ['y_v', 'y_v, mm'],
];
for (const [name, label] of PARAMS) {
  const cell = (end, which) => {
    const input = Object.assign(document.createElement('input'), { type: 'number', step: 'any', id: `${end}-${name}` });
    input.setAttribute('aria-label', `${label} ${which}`);
    return elem('td', input);
  };
  $('bounds-rows').appendChild(elem('tr', rowHead(label), cell('lo', 'lowest'), cell('hi', 'highest')));
}
$('bounds-clear').addEventListener('click', () => {
  for (const [name] of PARAMS) $(`lo-${name}`).value = $(`hi-${name}`).value = '';
});
