// Entry point: find the page's elements and start the app.
import "./style.css";
import { FluocastApp, type AppElements } from "./app";

function byId<T extends HTMLElement>(id: string, type: { new (): T }): T {
  const node = document.getElementById(id);
  if (!(node instanceof type)) throw new Error(`index.html lacks #${id}`);
  return node;
}

const elements: AppElements = {
  app: byId("app", HTMLElement),
  panel: byId("panel", HTMLElement),
  canvas: byId("view", HTMLCanvasElement),
  quality: byId("quality", HTMLElement),
  scaleBar: byId("scale-bar", HTMLElement),
  connection: byId("connection", HTMLElement),
  toast: byId("toast", HTMLElement),
  help: byId("help", HTMLElement),
  panelToggle: byId("panel-toggle", HTMLButtonElement),
};

new FluocastApp(elements).start();
