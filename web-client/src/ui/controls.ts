// Small accessible form controls: every control has a visible label, a keyboard-operable input and
// a setter that the store-driven render calls (skipped while the user is editing that control, so
// a server echo never fights the pointer).

let nextId = 0;
function uniqueId(prefix: string): string {
  return `${prefix}-${++nextId}`;
}

export function el<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  props: Partial<Record<string, string>> = {},
  children: (Node | string)[] = [],
): HTMLElementTagNameMap[K] {
  const node = document.createElement(tag);
  for (const [name, value] of Object.entries(props)) {
    if (value !== undefined) node.setAttribute(name, value);
  }
  node.append(...children);
  return node;
}

function isEditing(node: Element): boolean {
  return node === document.activeElement;
}

export interface SliderOptions {
  label: string;
  name: string; // stable name for tests and automation (data-control)
  min: number;
  max: number;
  step: number;
  digits: number;
  onChange(value: number): void;
}

export interface SliderControl {
  element: HTMLElement;
  set(value: number): void;
}

export function slider(o: SliderOptions): SliderControl {
  const id = uniqueId(o.name);
  const range = el("input", { type: "range", id, min: String(o.min), max: String(o.max), step: String(o.step), "data-control": o.name });
  const number = el("input", {
    type: "number",
    min: String(o.min),
    max: String(o.max),
    step: String(o.step),
    "aria-label": `${o.label} value`,
    "data-control": `${o.name}-value`,
  });
  const label = el("label", { for: id }, [o.label]);
  let dragging = false;
  range.addEventListener("pointerdown", () => (dragging = true));
  range.addEventListener("pointerup", () => (dragging = false));
  range.addEventListener("input", () => {
    const v = Number(range.value);
    number.value = v.toFixed(o.digits);
    o.onChange(v);
  });
  const commitNumber = () => {
    const v = Number(number.value);
    if (!Number.isFinite(v) || number.value.trim() === "") return;
    const clamped = Math.min(Math.max(v, o.min), o.max);
    range.value = String(clamped);
    o.onChange(clamped);
  };
  number.addEventListener("change", commitNumber);
  number.addEventListener("keydown", (e) => {
    if (e.key === "Enter") commitNumber();
  });
  return {
    element: el("div", { class: "slider" }, [label, range, number]),
    set(value: number) {
      if (dragging || isEditing(number)) return;
      range.value = String(value);
      number.value = value.toFixed(o.digits);
    },
  };
}

export interface CheckControl {
  element: HTMLElement;
  set(value: boolean): void;
}

export function checkbox(label: string, name: string, onChange: (value: boolean) => void): CheckControl {
  const id = uniqueId(name);
  const input = el("input", { type: "checkbox", id, "data-control": name });
  input.addEventListener("change", () => onChange(input.checked));
  return {
    element: el("div", { class: "check" }, [input, el("label", { for: id }, [label])]),
    set(value: boolean) {
      input.checked = value;
    },
  };
}

export interface RadioControl<T extends string> {
  element: HTMLElement;
  set(value: T): void;
}

export function radioGroup<T extends string>(
  legend: string,
  name: string,
  options: { value: T; label: string }[],
  onChange: (value: T) => void,
): RadioControl<T> {
  const group = uniqueId(name);
  const inputs = options.map((option) => {
    const id = uniqueId(`${name}-${option.value}`);
    const input = el("input", { type: "radio", id, name: group, value: option.value, "data-control": `${name}-${option.value}` });
    input.addEventListener("change", () => {
      if (input.checked) onChange(option.value);
    });
    return { input, node: el("span", {}, [input, el("label", { for: id }, [` ${option.label}`])]) };
  });
  const fieldset = el("div", { class: "radio-row", role: "radiogroup", "aria-label": legend }, inputs.map((i) => i.node));
  return {
    element: fieldset,
    set(value: T) {
      for (const { input } of inputs) input.checked = input.value === value;
    },
  };
}

export function section(title: string, name: string, children: Node[]): HTMLElement {
  const id = uniqueId(`section-${name}`);
  return el("section", { "aria-labelledby": id, "data-panel": name }, [el("h2", { id }, [title]), ...children]);
}
