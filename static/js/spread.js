// Markers that would lie on top of each other at this zoom (a robot docked on
// the charging station, the station on its place) are spread around their
// common centre, each with a thin line back to where it really is, so every
// vehicle and place can be tapped at any zoom on any screen. The markers keep
// their true positions; only their pictures move (a CSS translate), and they
// close up again when the farmer zooms in far enough to tell them apart.

const GAP_PX = 4; // between two pictures of a pile, and what counts as touching

export class Spreader {
  constructor(map) {
    this.map = map;
    this.sources = [];
    this.pending = false;
    map.on("zoomend viewreset", () => this.soon());
  }

  // source() gives [{marker, face, order}]: `face` is the element to move, and
  // `order` sorts a pile (lower first: the station and places above the robots).
  add(source) {
    this.sources.push(source);
    this.soon();
  }

  soon() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.spread();
    });
  }

  spread() {
    const items = this.sources.flatMap((source) => source())
      .filter((item) => item.face && this.map.hasLayer(item.marker));
    for (const item of items) {
      item.at = this.map.latLngToLayerPoint(item.marker.getLatLng());
      item.box = footprint(item.face);
    }
    for (const pile of piles(items)) {
      if (pile.length === 1) shift(pile[0], 0, 0);
      else stack(pile);
    }
  }
}

// What a picture covers around its true position: the symbol and the name under it.
function footprint(face) {
  const half = face.offsetWidth / 2;
  const label = face.querySelector(".vehicle-label");
  const wide = Math.max(half, label ? label.offsetWidth / 2 : 0);
  const below = label ? label.offsetTop + label.offsetHeight - face.offsetHeight / 2 : half;
  return { left: -wide, right: wide, top: -face.offsetHeight / 2, bottom: below };
}

function touching(a, b) {
  return a.at.x + a.box.left < b.at.x + b.box.right + GAP_PX
    && b.at.x + b.box.left < a.at.x + a.box.right + GAP_PX
    && a.at.y + a.box.top < b.at.y + b.box.bottom + GAP_PX
    && b.at.y + b.box.top < a.at.y + a.box.bottom + GAP_PX;
}

// Pictures that touch, transitively: each pile is spread as one.
function piles(items) {
  const left = new Set(items);
  const result = [];
  for (const item of items) {
    if (!left.has(item)) continue;
    left.delete(item);
    const pile = [item];
    for (let i = 0; i < pile.length; i += 1) {
      for (const other of [...left]) {
        if (touching(pile[i], other)) {
          left.delete(other);
          pile.push(other);
        }
      }
    }
    result.push(pile);
  }
  return result;
}

// One above the other around the pile's centre (the station and places on top), so
// every symbol and every name can be read and tapped.
function stack(pile) {
  pile.sort((a, b) => a.order - b.order || a.name.localeCompare(b.name));
  const centre = pile.reduce((sum, item) => sum.add(item.at), L.point(0, 0)).divideBy(pile.length);
  const height = (item) => item.box.bottom - item.box.top;
  const total = pile.reduce((sum, item) => sum + height(item), 0) + GAP_PX * 2 * (pile.length - 1);
  let top = centre.y - total / 2;
  for (const item of pile) {
    const y = top - item.box.top; // where its true position goes so its box starts at `top`
    shift(item, centre.x - item.at.x, y - item.at.y);
    top += height(item) + GAP_PX * 2;
  }
}

function shift(item, dx, dy) {
  item.face.style.translate = dx || dy ? `${dx.toFixed(1)}px ${dy.toFixed(1)}px` : "";
  item.face.dataset.spread = dx || dy ? "true" : "false";
  const holder = item.marker.getElement();
  let tether = holder.querySelector(":scope > .tether");
  if (!dx && !dy) {
    tether?.remove();
    return;
  }
  if (!tether) {
    tether = document.createElement("span");
    tether.className = "tether";
    holder.prepend(tether);
  }
  // From the marker's anchor (its true position) to the moved picture's centre.
  const anchor = item.marker.options.icon.options.iconAnchor;
  tether.style.left = `${anchor[0]}px`;
  tether.style.top = `${anchor[1]}px`;
  tether.style.width = `${Math.hypot(dx, dy)}px`;
  tether.style.transform = `rotate(${Math.atan2(dy, dx)}rad)`;
}
