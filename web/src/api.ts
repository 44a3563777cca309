// The studio's HTTP API as the page uses it: same-origin JSON with the cookie the first visit
// set; the control token (who may move the robot) kept for this tab; errors as words.

export class ApiError extends Error {
  constructor(
    readonly status: number,
    message: string,
    readonly what: string,
  ) {
    super(message);
  }
}

/** What a refusal means, in words, with the server's reason. */
export function refusalWords(e: unknown): string {
  if (!(e instanceof ApiError)) return e instanceof Error ? e.message : String(e);
  const lead: Record<number, string> = {
    401: 'Signed out',
    403: 'Not allowed',
    404: 'Not found',
    409: 'Refused (conflict)',
    413: 'Too large',
    415: 'Refused',
    422: 'Refused',
    0: 'No answer from the studio',
  };
  const l = lead[e.status] ?? (e.status >= 500 ? 'The studio failed' : `Error ${e.status}`);
  return `${l}: ${e.message}`;
}

export const CONTROL_KEY = 'ec-studio-control';

export class Api {
  /** Called when the server says the token is no longer good (it restarted, or a bad link). */
  onSignedOut: (() => void) | null = null;
  control: { client: string; token: string } | null = null;

  constructor(
    readonly base = '',
    private fetcher: typeof fetch = (...a) => fetch(...a),
    private storage: Pick<Storage, 'getItem' | 'setItem' | 'removeItem'> | null = null,
  ) {
    const saved = storage?.getItem(CONTROL_KEY);
    if (saved) {
      try {
        this.control = JSON.parse(saved);
      } catch {
        storage?.removeItem(CONTROL_KEY);
      }
    }
  }

  setControl(c: { client: string; token: string } | null): void {
    this.control = c;
    if (c) this.storage?.setItem(CONTROL_KEY, JSON.stringify(c));
    else this.storage?.removeItem(CONTROL_KEY);
  }

  async request<T>(method: string, path: string, body?: unknown): Promise<T> {
    const headers: Record<string, string> = { Accept: 'application/json' };
    if (method !== 'GET') headers['Content-Type'] = 'application/json';
    if (this.control) headers['X-Control-Token'] = this.control.token;
    let r: Response;
    try {
      r = await this.fetcher(this.base + path, {
        method,
        headers,
        body: method === 'GET' ? undefined : JSON.stringify(body ?? {}),
        credentials: 'same-origin',
      });
    } catch (e) {
      throw new ApiError(0, `${method} ${path}: ${(e as Error).message}`, path);
    }
    const text = await r.text();
    let data: unknown = null;
    try {
      data = text ? JSON.parse(text) : null;
    } catch {
      data = text;
    }
    if (!r.ok) {
      if (r.status === 401) this.onSignedOut?.();
      const msg =
        data && typeof data === 'object' && 'error' in data
          ? String((data as { error: unknown }).error)
          : `${method} ${path}: HTTP ${r.status}`;
      throw new ApiError(r.status, msg, path);
    }
    return data as T;
  }

  get<T>(path: string): Promise<T> {
    return this.request<T>('GET', path);
  }

  post<T>(path: string, body?: unknown): Promise<T> {
    return this.request<T>('POST', path, body);
  }
}
