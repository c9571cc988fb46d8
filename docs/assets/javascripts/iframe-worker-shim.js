// A Web Worker polyfill for pages opened from the file system (file://), where browsers refuse
// to start workers: the worker's script runs in a hidden iframe of the same origin, and the
// messages pass as events.  Material's offline plugin uses the polyfill listed in mkdocs.yml's
// extra.polyfills whose name says iframe-worker (this one) instead of fetching its own from a
// CDN, so the search works with no network at all.
(function () {
  if (location.protocol !== "file:") return;

  class IframeWorker extends EventTarget {
    constructor(url) {
      super();
      this.onmessage = null;
      this.onerror = null;
      const frame = document.createElement("iframe");
      frame.hidden = true;
      document.documentElement.appendChild(frame);
      const scope = frame.contentWindow;
      this.scope = scope;
      scope.postMessage = (data) => this.emit(new MessageEvent("message", { data }));
      scope.importScripts = () => {
        throw new Error("importScripts is not available to a worker of a file:// page");
      };
      this.ready = new Promise((resolve) => {
        const script = scope.document.createElement("script");
        script.src = new URL(url, location.href).href;
        script.onload = resolve;
        script.onerror = () => this.emit(new ErrorEvent("error", { message: "cannot load " + url }));
        scope.document.head.appendChild(script);
      });
    }

    emit(event) {  // to the page, asynchronously as a worker's messages arrive
      setTimeout(() => {
        this.dispatchEvent(event);
        const handler = event.type === "message" ? this.onmessage : this.onerror;
        if (typeof handler === "function") handler.call(this, event);
      }, 0);
    }

    postMessage(data) {  // to the worker, once its script has run
      this.ready.then(() => this.scope.dispatchEvent(new this.scope.MessageEvent("message", { data })));
    }

    terminate() {
      if (this.scope.frameElement) this.scope.frameElement.remove();
    }
  }

  window.Worker = IframeWorker;
})();
