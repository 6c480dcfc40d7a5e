// "People" panel (issue #5): who is connected with their roles, who presents and who looks around
// independently; the owner's hand-over buttons (give / take control, presenter, take everything
// back); and this client's follow / look-around toggle. Renders from the store only.
import { actionsFor, type Participant, type ParticipantAction, type RoleName } from "../presence";
import type { ClientState, StateKey } from "../store";
import { el, radioGroup, section } from "./controls";

export interface PresenceActions {
  participant(action: ParticipantAction, clientId: number): void;
  takeControl(): void;
  setIndependent(independent: boolean): void;
}

const kActionLabels: Record<ParticipantAction, string> = {
  grant: "Give control",
  revoke: "Revoke control",
  present: "Make presenter",
  unpresent: "Stop presenting",
};

export function describeParticipant(p: Participant, myId: number): string {
  const tags = [p.role || "?"];
  if (p.presenter) tags.push("presenter");
  tags.push(p.independent ? "looking around" : "following");
  return `${p.name || `client ${p.clientId}`}${p.clientId === myId ? " (you)" : ""} — ${tags.join(", ")}`;
}

export class PresencePanel {
  readonly element: HTMLElement;
  private readonly list = el("ul", { class: "presence-list", "data-info": "presence", "aria-label": "Connected clients" });
  private readonly follow;
  private readonly takeBack: HTMLButtonElement;
  private readonly summary = el("div", { class: "muted", "data-info": "presence-summary" });

  constructor(private readonly actions: PresenceActions) {
    this.follow = radioGroup<"follow" | "independent">("Camera", "follow", [
      { value: "follow", label: "Follow the shared view" },
      { value: "independent", label: "Look around on my own" },
    ], (v) => actions.setIndependent(v === "independent"));
    this.takeBack = el("button", { type: "button", "data-control": "take-control", title: "Everyone else becomes a viewer; you present" }, ["Take control back"]);
    this.takeBack.addEventListener("click", () => actions.takeControl());
    this.element = section("People", "presence", [this.list, this.summary, this.follow.element, el("div", { class: "button-row" }, [this.takeBack])]);
  }

  render(state: Readonly<ClientState>, changed: ReadonlySet<StateKey>): void {
    if (!changed.has("presence") && !changed.has("role") && !changed.has("clientId")) return;
    const presence = state.presence;
    const me = state.clientId;
    this.takeBack.hidden = state.role !== "owner";
    if (presence === null) {
      this.list.replaceChildren();
      this.summary.textContent = "";
      return;
    }
    const rows = presence.participants.map((p) => {
      const buttons = actionsFor(state.role as RoleName, me, p).map((action) => {
        const b = el("button", { type: "button", "data-action": action, "data-control": `${action}-${p.clientId}` }, [kActionLabels[action]]);
        b.addEventListener("click", () => this.actions.participant(action, p.clientId));
        return b;
      });
      const attrs: Record<string, string> = { class: "presence-row", "data-client-id": String(p.clientId), "data-role": p.role };
      if (p.clientId === me) attrs["data-self"] = "true";
      if (p.presenter) attrs["data-presenter"] = "true";
      if (p.independent) attrs["data-independent"] = "true";
      return el("li", attrs, [el("span", {}, [describeParticipant(p, me)]), ...(buttons.length > 0 ? [el("span", { class: "button-row" }, buttons)] : [])]);
    });
    this.list.replaceChildren(...rows);
    const mine = presence.participants.find((p) => p.clientId === me);
    this.follow.set(mine?.independent ? "independent" : "follow");
    this.summary.textContent = `${presence.participants.length} connected · ${presence.independentViews}/${presence.maxIndependentViews} looking around`;
  }
}
