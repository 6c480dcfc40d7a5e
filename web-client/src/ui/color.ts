// Colour conversions between the protocol's float RGB in [0,1] and <input type=color> hex.
import type { Rgb } from "../protocol";

function clamp01(v: number): number {
  return Number.isFinite(v) ? Math.min(Math.max(v, 0), 1) : 0;
}

export function rgbToHex(c: Rgb): string {
  const hex = (v: number) => Math.round(clamp01(v) * 255).toString(16).padStart(2, "0");
  return `#${hex(c.r)}${hex(c.g)}${hex(c.b)}`;
}

export function hexToRgb(hex: string): Rgb | null {
  const m = /^#([0-9a-f]{2})([0-9a-f]{2})([0-9a-f]{2})$/i.exec(hex.trim());
  if (m === null) return null;
  return { r: parseInt(m[1] as string, 16) / 255, g: parseInt(m[2] as string, 16) / 255, b: parseInt(m[3] as string, 16) / 255 };
}
